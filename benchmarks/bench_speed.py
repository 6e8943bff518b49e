"""Wall time, CPU time, peak memory and CPU per texel of `styletex-usd stylize`, with one worker, for
the scenes the speed targets name, at both presets, beside the painter of an earlier commit.

Cases (`--only` picks some):

- `market`: the bundled example scene (8 objects, style `examples/styles/ink.png`);
- `props`: a generated scene of 100 props of mixed sizes (`benchmarks/evaluate/props_scene.py`);
- `big`: one object on a 4096^2 texture nearly all of it covered (the market's barrel alone at
  `--texel-density 25`).

Every run is a fresh process with a fresh output folder and `--workers 1`. CPU s is the command and
its workers together (`wait4`), peak RSS the largest process's, texels the texels of every texture
written (width x height), CPU us per texel their quotient. With `--before REF` the same runs are made
with the code of commit REF (`git archive`, read-only: nothing of the working tree changes) right
after each current run, and a last column says whether the two wrote the same texture bytes.

    python benchmarks/bench_speed.py --before 5857d77                      # every case, both presets
    python benchmarks/bench_speed.py --only market --presets default --before 5857d77
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_SCENE = ROOT / "examples" / "scenes" / "market" / "market.usda"
STYLE = ROOT / "examples" / "styles" / "ink.png"
sys.path.insert(0, str(ROOT))  # benchmarks.evaluate: the measures and scenes, not installed with the package

from benchmarks.evaluate.props_scene import write_props_scene  # noqa: E402 - the scene the tests share, found once on sys.path

CASES = ("market", "props", "big")


def load() -> str:
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "?"


def texture_texels(path: Path) -> int:
    """Width x height of a written texture (a PNG's header; anything else through OpenImageIO)."""
    if path.suffix.lower() == ".png":
        with path.open("rb") as f:
            header = f.read(24)
        width, height = struct.unpack(">II", header[16:24])
        return width * height
    import OpenImageIO as oiio

    image = oiio.ImageInput.open(str(path))
    spec = image.spec()
    image.close()
    return spec.width * spec.height


def run_stylize(code: Path, scene: Path, preset: str, outdir: Path, extra: list[str]) -> dict:
    """One stylize process of the code under ``code``: wall and CPU seconds, peak RSS (MiB) of the
    largest process of its tree, texels written, and a digest of the textures."""
    cmd = [sys.executable, "-m", "styletex_usd.cli.main", "stylize", str(scene), "--style", str(STYLE)]
    shipped = code / "pipelines" / f"{preset}.toml"  # that code's own preset of the name
    cmd += ["--preset", str(shipped) if shipped.is_file() else preset]
    cmd += ["-o", str(outdir), "--json", "--quiet", "--workers", "1", *extra]
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(code)}
    before = load()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, env=env, cwd=code)
        _, status, usage = os.wait4(proc.pid, 0)  # reaps it, with the rusage of its whole tree
        wall = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    if os.waitstatus_to_exitcode(status) not in (0, 1):
        raise SystemExit(f"stylize failed ({os.waitstatus_to_exitcode(status)}):\n{stderr.decode()}")
    summary = json.loads(stdout)
    textures = sorted(outdir.glob("objects/*/basecolor.*"))
    digest = hashlib.sha256()
    for path in textures:
        digest.update(path.relative_to(outdir).as_posix().encode() + path.read_bytes())
    texels = sum(texture_texels(p) for p in textures if p.suffix.lower() in (".png", ".exr"))
    cpu = usage.ru_utime + usage.ru_stime
    return {
        "objects": len(summary["objects"]),
        "wall": wall,
        "cpu": cpu,
        "peak_mib": usage.ru_maxrss / 1024.0,
        "texels": texels,
        "us_per_texel": cpu / max(texels, 1) * 1e6,
        "digest": digest.hexdigest(),
        "load": f"{before} -> {load()}",
    }


def export_commit(ref: str, folder: Path) -> Path:
    """The tree of commit ``ref`` written under ``folder`` (the working tree is not touched)."""
    folder.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


#: The example scene's barrel alone, at a texel density that gives it one 4096^2 texture (preview
#: sizes textures to half the density it is given).
BIG_OBJECT = {"preview": ["--prim", "/Market/Barrel/Barrel", "--texel-density", "50"]}
BIG_OBJECT_DEFAULT = ["--prim", "/Market/Barrel/Barrel", "--texel-density", "25"]


def row(label: str, preset: str, run: dict, before: dict | None) -> str:
    cells = [label, preset, str(run["objects"]), f"{run['texels'] / 1e6:.2f}"]
    cells += [f"{run['wall']:.1f}", f"{run['cpu']:.1f}", f"{run['peak_mib']:.0f}", f"{run['us_per_texel']:.1f}"]
    if before is not None:
        cells += [f"{before['wall']:.1f}", f"{before['cpu']:.1f}", f"{before['peak_mib']:.0f}"]
        cells += [f"{before['us_per_texel']:.1f}", "yes" if before["digest"] == run["digest"] else "no"]
    cells.append(run["load"])
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="+", choices=CASES, default=list(CASES), help="the cases to run")
    parser.add_argument("--presets", nargs="+", default=["preview", "default"])
    parser.add_argument("--props", type=int, default=100, help="props in the generated scene")
    parser.add_argument("--before", metavar="REF", help="also run the code of this commit, beside each run")
    parser.add_argument(
        "--now",
        nargs=argparse.REMAINDER,
        default=[],
        help="options for the current code's runs only (last), e.g. --now --colors painting to compare "
        "bytes with a commit from before that option",
    )
    args = parser.parse_args()

    threads = os.environ.get("OMP_NUM_THREADS", "default")
    print(f"machine: {os.cpu_count()} CPU cores, load average {load()} (1/5/15 min); OMP_NUM_THREADS {threads}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        before_code = export_commit(args.before, tmp_path / "before") if args.before else None
        scenes = {}  # in the order --only names them
        for case in dict.fromkeys(args.only):
            if case == "market":
                scenes["market"] = (EXAMPLE_SCENE, [])
            elif case == "props":
                props = write_props_scene(tmp_path / "props" / "props.usda", args.props)
                scenes[f"{args.props} props"] = (props, [])
            else:
                scenes["4096^2 object"] = (EXAMPLE_SCENE, None)
        cells = ["scene", "preset", "objects", "Mtexels", "wall s", "CPU s", "peak RSS MiB", "CPU us/texel"]
        if before_code is not None:
            cells += [f"{args.before}: wall s", "CPU s", "peak RSS MiB", "CPU us/texel", "same bytes"]
        cells.append("load")
        print("\n| " + " | ".join(cells) + " |")
        print("|" + "---|" * len(cells))
        for label, (scene, extra) in scenes.items():
            for preset in args.presets:
                name = f"{label}-{preset}".replace(" ", "_").replace("^", "")
                options = BIG_OBJECT.get(preset, BIG_OBJECT_DEFAULT) if extra is None else extra
                run = run_stylize(ROOT, scene, preset, tmp_path / f"{name}-now", [*options, *args.now])
                before = None
                if before_code is not None:
                    before = run_stylize(before_code, scene, preset, tmp_path / f"{name}-before", options)
                print(row(label, preset, run, before), flush=True)
    print(f"\nload average at the end: {load()}")


if __name__ == "__main__":
    main()
