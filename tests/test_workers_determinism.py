"""The same inputs and ``--seed`` give the same bytes at any thread count and any ``--workers``, in
one process or in worker processes, on one machine or split over farm nodes of different sizes.

The settings here are chosen so that the bytes *would* differ without the one-thread rule: at two
intra-op threads, two runs of these objects gave different EXR bytes every time (CPU reductions
depend on the thread count and on scheduling). Each run is a real process with its own thread
settings in the environment, as on a farm node."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _farm_scene import FAST, STYLE_IMAGE, run_cli, summary_without_timing, textures, tree_digest
from _paths import SCENES_DIR

from benchmarks.evaluate.props_scene import write_props_scene

pytestmark = pytest.mark.slow

# The shipped preview preset's optimised path (embedded guidance, 128^2 views, 4,096 patches a
# level), a few iterations, both formats; tests/test_quilting_run.py does the same for the painter.
ARGS = [
    "--preset",
    "preview",
    "--guidance",
    "embedded",
    "--iterations",
    "12",
    "--resolution",
    "64",
    "--format",
    "both",
    "--seed",
    "3",
]
LAYER = "props.styletex.usda"


def threads_env(threads: int) -> dict[str, str]:
    """A node with this many threads for OpenMP/MKL/OpenBLAS (torch's intra-op default follows)."""
    return {name: str(threads) for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}


def stylize(scene: Path, out: Path, *extra: str, threads: int = 2) -> dict:
    done = run_cli(
        ["stylize", scene, "--style", STYLE_IMAGE, *ARGS, "-o", out, "--json", *extra],
        env=threads_env(threads),
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    summary["stderr"] = done.stderr
    return summary


def outputs(out: Path) -> dict[str, str]:
    """Every texture, the layer, and every result record but its timing, by relative path."""
    digest = {k: v for k, v in tree_digest(out).items() if "basecolor" in k or k.endswith(".usda")}
    for record in out.glob("objects/*/result.json"):
        data = json.loads(record.read_text())
        data.pop("seconds")
        for how in ("cached", "reason", "changed"):  # how the result came about, not what it is
            data.pop(how)
        digest[record.relative_to(out).as_posix()] = json.dumps(data, sort_keys=True).replace(str(out), "<OUT>")
    return digest


def comparable(summary: dict, out: Path) -> dict:
    data = summary_without_timing(json.dumps({k: v for k, v in summary.items() if k != "stderr"}))
    return json.loads(json.dumps(data).replace(str(out.resolve()), "<OUT>"))


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    # A box, a cylinder and a sphere of mixed sizes (one of them unwrapped by xatlas: index 4).
    return write_props_scene(tmp_path_factory.mktemp("determinism") / "scene" / "props.usda", 5)


@pytest.fixture(scope="module")
def reference(scene) -> tuple[Path, dict]:
    out = scene.parent.parent / "reference"
    return out, stylize(scene, out, "--workers", "1")


def test_two_threads_twice_and_two_workers_give_the_same_bytes(scene, reference):
    ref_out, ref_summary = reference
    assert len(ref_summary["objects"]) == 5 and not ref_summary["failed"]
    again = scene.parent.parent / "again"
    again_summary = stylize(scene, again, "--workers", "1")
    workers = scene.parent.parent / "workers"
    workers_summary = stylize(scene, workers, "--workers", "2")

    assert outputs(again) == outputs(ref_out)
    assert outputs(workers) == outputs(ref_out)
    assert len([k for k in outputs(ref_out) if "basecolor" in k]) == 10  # png + exr per object
    # The JSON summary has the same shape and content (objects in the same order).
    assert comparable(workers_summary, workers) == comparable(ref_summary, ref_out)
    assert comparable(again_summary, again) == comparable(ref_summary, ref_out)

    # --force with workers: every object computed again, to the same bytes.
    forced = stylize(scene, workers, "--workers", "2", "--force")
    assert not any(o["cached"] for o in forced["objects"])
    assert outputs(workers) == outputs(ref_out)

    # Progress with workers still shows every object start and finish, at its place in the scene.
    lines = workers_summary["stderr"].splitlines()
    for prim in (o["prim"] for o in ref_summary["objects"]):
        assert any(line.endswith(f"<{prim}>: 12 iterations") for line in lines), prim
        assert any(f"<{prim}>: done in" in line for line in lines), prim


def test_a_farm_of_a_16_and_a_2_core_node_equals_one_stylize(scene, reference):
    """plan -> the same task on a 16-thread node with 16 workers and on a 1-thread node in one
    process: the same bytes; the other task on a 2-thread node; assemble == one stylize."""
    ref_out, ref_summary = reference
    farms = {}
    for name in ("node16", "node2"):
        out = scene.parent.parent / name
        planned = run_cli(
            ["plan", scene, "--style", STYLE_IMAGE, *ARGS, "--tasks", "2", "-o", out, "--json"], env=threads_env(2)
        )
        assert planned.returncode == 0, planned.stderr
        farms[name] = (out, json.loads(planned.stdout))

    def run_task(name: str, index: int, *extra: str, threads: int) -> None:
        task = farms[name][1]["tasks"][index]
        done = run_cli([*task["argv"][3:], *extra], env=threads_env(threads), timeout=300)
        assert done.returncode == 0, done.stderr

    run_task("node16", 0, "--workers", "16", threads=16)
    run_task("node2", 0, "--workers", "1", threads=1)
    task0 = farms["node16"][1]["tasks"][0]
    prims = task0["objects"]
    assert len(prims) >= 2
    big, small = (farms[name][0] for name in ("node16", "node2"))
    for tree in (big, small):
        assert {k for k in outputs(tree) if k.endswith(".usda")} == {"tasks/task-0000.usda"}
    assert outputs(big) == outputs(small)  # the same task on both nodes: the same bytes

    run_task("node16", 1, threads=2)  # the default: as many workers as this machine has cores
    assembled = run_cli(["assemble", big / "manifest.json", "--json"], env=threads_env(2))
    assert assembled.returncode == 0, assembled.stderr
    assert (big / LAYER).read_bytes() == (ref_out / LAYER).read_bytes()
    ref = {k: v for k, v in outputs(ref_out).items() if k.startswith("objects/")}
    assert {k: v for k, v in outputs(big).items() if k.startswith("objects/")} == ref
    summary = json.loads(assembled.stdout)
    assert comparable(summary, big) == comparable(ref_summary, ref_out)


def _bad_mesh_scene(folder: Path) -> Path:
    """One mesh of each way a mesh goes wrong through workers, the fewest that show them all: one
    that fails in its worker (every triangle of zero area), one the scan refuses before any worker
    (NaN points), one without faces (skipped), one a worker cleans (a sliver and a duplicate) and one
    it gives new UVs (NaN UVs), beside a good one. tests/test_badinput_meshes.py runs every kind."""
    from _bad_meshes import write_bad_mesh_scene

    kinds = {"Good", "AllZeroArea", "NanPoint", "NoFaces", "ZeroAreaAndDuplicates", "NanUVs"}
    return write_bad_mesh_scene(folder / "bad.usda", kinds)


def _instanced_scene(folder: Path) -> Path:
    scene = SCENES_DIR / "full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/vehicleVariants.usda"
    if not scene.is_file():
        pytest.skip(f"shared scene missing: {scene}")
    return scene


@pytest.mark.parametrize("make", [_bad_mesh_scene, _instanced_scene], ids=["failed-meshes", "instanced"])
def test_failed_and_instanced_meshes_through_workers_equal_one_process(tmp_path, make):
    """Meshes failing in the pipeline and meshes the scan refuses (exit 1), or instanced prototypes
    bound through their instance roots: the same summary, layer and textures from two workers as
    from one process."""
    scene = make(tmp_path / "scene")
    runs = {}
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        args = ["stylize", scene, "--style", STYLE_IMAGE, *FAST, "--json", "-o", out, "--workers", workers]
        done = run_cli(args, timeout=300)
        assert done.returncode in (0, 1), done.stderr
        runs[workers] = (out, done)
    (one, single), (two, parallel) = runs["1"], runs["2"]
    assert parallel.returncode == single.returncode
    assert comparable(json.loads(parallel.stdout), two) == comparable(json.loads(single.stdout), one)
    layer = f"{scene.stem}.styletex.usda"
    assert (two / layer).read_text() == (one / layer).read_text().replace(str(one), str(two))
    assert textures(two) == textures(one) != {}
    if make is _bad_mesh_scene:
        assert parallel.returncode == 1 and json.loads(parallel.stdout)["failed"]
