"""Every link and picture of the README and docs/*.md leads somewhere: a file of the checkout and,
for ``page.md#anchor``, a heading of that page (as GitHub names its anchors). The README is short
and points into docs/, so a page or heading renamed without its links shows here."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted(ROOT.glob("docs/*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = page.read_text(encoding="utf-8")
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)  # a '#' in a code block is no heading
    return {anchor(line.lstrip("#")) for line in text.splitlines() if re.match(r"#{1,6} ", line)}


def local_links(page: Path):
    text = re.sub(r"^```.*?^```", "", page.read_text(encoding="utf-8"), flags=re.M | re.S)
    text = re.sub(r"`[^`\n]*`", "", text)  # code spans are not links
    for target in LINK.findall(text):
        if not re.match(r"[a-z]+:", target):  # http:, https:, mailto: are not checked here
            yield target


def test_every_local_link_and_picture_exists():
    broken = []
    for page in PAGES:
        for target in local_links(page):
            path, _, fragment = target.partition("#")
            where = (page.parent / path).resolve() if path else page
            if not where.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such file)")
            elif fragment and where.suffix == ".md" and fragment not in anchors(where):
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading in {where.name})")
    assert not broken, "\n".join(broken)


def test_the_checker_sees_links_and_headings():
    assert anchor("Results: the four shared paintings at `default`") == "results-the-four-shared-paintings-at-default"
    readme = list(local_links(ROOT / "README.md"))
    assert "docs/cli.md" in readme and any(t.startswith("docs/img/") for t in readme)


def test_the_readme_is_a_page_a_user_reads_in_minutes():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 400, f"README.md has {len(lines)} lines: move the details into docs/ and link them"
