"""What the code and docs cite is in the repository: every ``docs/method.md, "Heading"`` names a
heading there, and nothing points outside the checkout for documentation."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CITING = [
    ROOT / "README.md",
    *ROOT.glob("docs/*.md"),
    *ROOT.glob("styletex_usd/**/*.py"),
    *ROOT.glob("pipelines/*.toml"),
]
CITING += [*ROOT.glob("benchmarks/**/*.py"), *ROOT.glob("examples/**/*.py")]


def headings() -> set[str]:
    text = (ROOT / "docs" / "method.md").read_text(encoding="utf-8")
    return {line.lstrip("#").strip() for line in text.splitlines() if line.startswith("#")}


def test_every_cited_section_of_the_method_exists():
    known = headings()
    cited = {}
    for path in CITING:
        text = re.sub(r"\s+", " ", path.read_text(encoding="utf-8").replace("#", " "))
        for name in re.findall(r'docs/method\.md, "([^"]+)"', text):
            cited.setdefault(name, path.relative_to(ROOT))
    assert cited, "the code cites no section of docs/method.md"
    missing = {name: str(where) for name, where in cited.items() if name not in known}
    assert not missing, f"cited but not a heading of docs/method.md: {missing}"


def test_references_to_the_method_are_to_the_repository_copy():
    outside = re.compile(r"\.\./shared|/work/|(?<!docs/)\bmethod\.md")
    wrong = [
        f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
        for path in CITING
        if path.name != "method.md"
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if outside.search(line)
    ]
    assert not wrong, "\n".join(wrong)
