"""A look that cannot be read is said: a texture the old look reads that does not resolve (moved,
renamed) or cannot be opened (corrupt) gives a warning naming the prim, the material input and the
path, on the console and per object in ``--json``; ``inspect`` marks it ``missing``; the object is
still painted from the rest of its look and the run exits 0, or 1 with ``--strict`` once everything
is written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _card_scene import write_card_scene
from _farm_scene import STYLE_IMAGE, invoke
from _mtlx_scene import write_mtlx_scene

RUN = ["--preset", "preview", "--resolution", "32"]
FERN = "/World/Fern"
CARD_TEXTURE = "./textures/cards.png"


@pytest.fixture
def cards(tmp_path) -> Path:
    return write_card_scene(tmp_path / "scene")


def stylize(scene: Path, out: Path, *extra):
    return invoke(["stylize", scene, "--style", STYLE_IMAGE, "-o", out, "--prim", FERN, *RUN, *extra])


def warning_lines(output: str) -> list[str]:
    return [line for line in output.splitlines() if line.startswith("warning:") and "old look" in line]


def test_a_missing_texture_is_warned_of_and_the_object_still_painted(cards, tmp_path):
    (cards.parent / "textures" / "cards.png").unlink()
    done = stylize(cards, tmp_path / "out", "--json")
    assert done.exit_code == 0, done.output

    lines = warning_lines(done.stderr)
    assert lines, done.stderr
    for line in lines:  # the prim, the material input and the path
        assert f"<{FERN}>" in line and f"@{CARD_TEXTURE}@ not found" in line, line
    assert any("diffuseColor (material </World/Looks/CardMat>)" in line for line in lines)
    assert any("opacity (material </World/Looks/CardMat>)" in line for line in lines)  # the cut-out's alpha

    (fern,) = json.loads(done.stdout)["objects"]
    assert fern["status"] == "ok" and all(Path(t).is_file() for t in fern["texture"])
    assert {(u["input"], u["path"], u["reason"]) for u in fern["unreadable"]} == {
        ("diffuseColor", CARD_TEXTURE, "not found"),
        ("opacity", CARD_TEXTURE, "not found"),
    }
    assert all(u["prim"] == FERN and u["material"] == "/World/Looks/CardMat" for u in fern["unreadable"])
    assert {line.removeprefix("warning: ") for line in lines} <= set(fern["warnings"])


def test_a_corrupt_texture_fails_a_strict_run_after_everything_is_written(cards, tmp_path):
    (cards.parent / "textures" / "cards.png").write_bytes(b"\x89PNG\r\n\x1a\n not a png at all")
    out = tmp_path / "out"
    done = stylize(cards, out, "--json", "--strict")
    assert done.exit_code == 1, done.output

    summary = json.loads(done.stdout)
    (fern,) = summary["objects"]
    assert fern["status"] == "ok" and summary["failed"] == []
    assert all(Path(t).is_file() for t in fern["texture"]) and Path(summary["output_layer"]).is_file()
    reasons = {u["reason"] for u in fern["unreadable"]}
    assert len(reasons) == 1 and reasons.pop().startswith("cannot be opened: "), fern["unreadable"]
    assert any("cannot be opened" in line and f"@{CARD_TEXTURE}@" in line for line in warning_lines(done.stderr))
    assert "--strict" in done.stderr and f"<{FERN}>" in done.stderr.split("--strict:")[-1]

    # The same run without --strict: the object is reused, still warned of, and the exit is 0.
    again = stylize(cards, out)
    assert again.exit_code == 0, again.output
    assert "up to date" in again.output and warning_lines(again.output)


def test_a_sound_look_gives_no_warning_and_strict_exits_0(cards, tmp_path):
    done = stylize(cards, tmp_path / "out", "--json", "--strict")
    assert done.exit_code == 0, done.output
    (fern,) = json.loads(done.stdout)["objects"]
    assert fern["unreadable"] == [] and not warning_lines(done.stderr)


def test_inspect_marks_a_missing_or_corrupt_texture(cards):
    texture = cards.parent / "textures" / "cards.png"
    sound = json.loads(invoke(["inspect", cards, "--json"]).stdout)
    assert {row["look"]["texture_status"] for row in sound["objects"]} == {"found"}

    texture.unlink()
    done = invoke(["inspect", cards, "--json"])
    assert done.exit_code == 0, done.output
    for row in json.loads(done.stdout)["objects"]:
        look = row["look"]
        assert look["texture"] == CARD_TEXTURE
        assert (look["texture_status"], look["texture_problem"]) == ("missing", "not found"), row["prim"]
    table = invoke(["inspect", cards])
    assert table.exit_code == 0 and "missing: not found" in table.output

    texture.write_bytes(b"GIF89a truncated")
    looks = [row["look"] for row in json.loads(invoke(["inspect", cards, "--json"]).stdout)["objects"]]
    assert {look["texture_status"] for look in looks} == {"missing"}
    assert all(look["texture_problem"].startswith("cannot be opened: ") for look in looks)


@pytest.mark.parametrize("native", [True, False], ids=["usd-materialx", "mtlx-file"])
def test_a_materialx_image_that_is_missing_is_said(tmp_path, native):
    scene = write_mtlx_scene(tmp_path / "scene", native=native)
    (tmp_path / "scene" / "textures" / "checker.png").unlink()
    board = "/Props/Board"

    looks = {row["prim"]: row["look"] for row in json.loads(invoke(["inspect", scene, "--json"]).stdout)["objects"]}
    assert (looks[board]["texture_status"], looks[board]["texture_problem"]) == ("missing", "not found")

    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, "-o", tmp_path / "out", "--prim", board, *RUN, "--json"])
    assert done.exit_code == 0, done.output
    (obj,) = json.loads(done.stdout)["objects"]
    assert obj["status"] == "ok"
    ((unread),) = obj["unreadable"]
    assert unread["prim"] == board and unread["input"] == "base_color" and unread["reason"] == "not found"
    assert unread["path"].endswith("checker.png")
    assert any(f"<{board}>: its old look's base_color" in line for line in warning_lines(done.stderr))


@pytest.mark.parametrize("damage", ["missing", "corrupt"])
def test_a_mtlx_file_that_cannot_be_read_is_said(tmp_path, damage):
    """The .mtlx document a material lives in (a moved or broken file): the whole surface."""
    scene = write_mtlx_scene(tmp_path / "scene")
    document = tmp_path / "scene" / "props.mtlx"
    if damage == "missing":
        document.unlink()
    else:
        document.write_text('<?xml version="1.0"?><materialx version="1.38"><nodegraph')
    board = "/Props/Board"
    reason = "not found" if damage == "missing" else "cannot be opened: "

    report = json.loads(invoke(["inspect", scene, "--json"]).stdout)
    look = next(row["look"] for row in report["objects"] if row["prim"] == board)
    assert look["mtlx_file_status"] == "missing" and look["mtlx_file_problem"].startswith(reason), look
    assert f"props.mtlx (missing: {reason}" in invoke(["inspect", scene]).output

    done = invoke(["stylize", scene, "--style", STYLE_IMAGE, "-o", tmp_path / "out", "--prim", board, *RUN, "--json"])
    assert done.exit_code == 0, done.output
    (obj,) = json.loads(done.stdout)["objects"]
    ((unread),) = obj["unreadable"]
    assert (unread["prim"], unread["input"], unread["path"]) == (board, "surface", str(document))
    assert unread["reason"].startswith(reason) and obj["status"] == "ok"
