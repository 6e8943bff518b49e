"""What a run tells the outside world: the ``Reporter`` protocol the CLI implements (Rich bars or
plain lines) and a silent one for library callers and tests."""

from __future__ import annotations

from typing import Protocol

from ..results import ObjectResult


class Reporter(Protocol):
    """What the run tells the outside world; the CLI implements it with Rich or plain lines."""

    def info(self, message: str) -> None: ...
    def warn(self, message: str) -> None: ...
    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None: ...
    # ``prim`` names the object when several are in flight (worker processes); None: the last started.
    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None: ...
    def object_finished(self, result: ObjectResult) -> None: ...


class SilentReporter:
    def info(self, message: str) -> None:
        pass

    def warn(self, message: str) -> None:
        pass

    def object_started(self, index: int, count: int, prim: str, iterations: int) -> None:
        pass

    def object_step(self, step: int, total: int, stats: dict[str, float], *, prim: str | None = None) -> None:
        pass

    def object_finished(self, result: ObjectResult) -> None:
        pass


# -- what a run says of the UVs it could not use ------------------------------------------------------

#: Why an authored UV set is not textured through, as a few words, by what its warning says
#: (``scene.primvars.read_uv_set`` at the scan, ``geometry.uv_unwrap.uv_problem`` when laid out).
UV_PROBLEM_KINDS = (
    ("overlapping islands", "overlapping islands"),
    ("(repeating)", "repeating (tiling) UVs"),
    ("zero UV area", "zero UV area"),
    ("NaN", "NaN or infinite values"),
    ("all zero", "all one value"),
    ("all the same value", "all one value"),
)


def uv_problem_kind(text: str) -> str:
    """The kind of UV problem a warning or ``uv_problem`` verdict names (``UV_PROBLEM_KINDS``);
    "malformed" for the rest (wrong element count, bad indices, no value, not 2-vectors)."""
    return next((kind for needle, kind in UV_PROBLEM_KINDS if needle in text), "malformed")


def _replaced_uv_problem(result: ObjectResult) -> str | None:
    """Why ``result``'s authored UV set was replaced by xatlas UVs, from its warnings; None when the
    mesh had no UV set to replace."""
    for warning in result.warnings:
        if "' is unusable (" in warning and "UV set '" in warning:  # laid out: uv_unwrap.ensure_uvs
            return warning
        if " UV primvar '" in warning and warning.endswith("using automatic UVs"):  # at the scan
            return warning
    return None


def _count(n: int, one: str, many: str) -> str:
    return f"{n:,} {one if n == 1 else many}"


def _written_as(primvars: list[str]) -> str:
    """``primvars:st_styletex (3 as primvars:st)``: the name most of them got first."""
    from collections import Counter

    counts = Counter(primvars).most_common()
    text = f"primvars:{counts[0][0]}"
    if len(counts) > 1:
        text += " (" + ", ".join(f"{n:,} as primvars:{name}" for name, n in counts[1:]) + ")"
    return text


def uv_fallback_lines(results: list[ObjectResult]) -> list[str]:
    """One line per kind of UV fallback among the finished objects, with the count and the primvar
    the output layer writes (``uv: 16 meshes have UV sets that overlap or are unusable (15
    overlapping islands, 1 all one value): they get new xatlas UVs, written as primvars:st_styletex
    (3 as primvars:st); ...``). Empty when every object is textured through its authored UVs. Each
    object's own warnings stay in ``--json``."""
    from collections import Counter

    replaced: list[tuple[str, str]] = []  # (kind, primvar)
    bare, repacked, tiled = [], [], []
    for result in results:
        if result.status != "ok" or not result.uv or not result.uv_primvar:
            continue
        if result.uv == "xatlas":
            problem = _replaced_uv_problem(result)
            if problem is None:
                bare.append(result.uv_primvar)
            else:
                replaced.append((uv_problem_kind(problem), result.uv_primvar))
        elif result.uv.startswith("repacked:"):
            repacked.append(result.uv_primvar)
        elif result.uv == "tiled":
            tiled.append(result.uv_primvar)
    lines = []
    if replaced:
        n = len(replaced)
        kinds = ", ".join(f"{count:,} {kind}" for kind, count in Counter(k for k, _ in replaced).most_common())
        lines.append(
            f"uv: {_count(n, 'mesh has a UV set that overlaps or is', 'meshes have UV sets that overlap or are')}"
            f" unusable ({kinds}): {'it gets' if n == 1 else 'they get'} new xatlas UVs, written as "
            f"{_written_as([p for _, p in replaced])}; {'its own set stays' if n == 1 else 'their own sets stay'}"
            " as authored"
        )
    if bare:
        lines.append(
            f"uv: {_count(len(bare), 'mesh has', 'meshes have')} no UVs: "
            f"{'it gets' if len(bare) == 1 else 'they get'} xatlas UVs, written as {_written_as(bare)}"
        )
    if repacked:
        lines.append(
            f"uv: {_count(len(repacked), 'mesh has its', 'meshes have their')} authored UV islands packed anew "
            f"by xatlas (--uv-repack), written as {_written_as(repacked)}; the authored sets stay"
        )
    if tiled:
        lines.append(
            f"uv: {_count(len(tiled), 'mesh is', 'meshes are')} too large for one texture at the scene's density "
            f"and {'repeats' if len(tiled) == 1 else 'repeat'} a tileable painting through new UVs, written as "
            f"{_written_as(tiled)}"
        )
    return lines
