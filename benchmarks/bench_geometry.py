"""Timing and memory of the geometry stages on synthetic spheres: xatlas UVs, Embree G-buffers, baking.

Prints one table row per mesh size. Peak RSS is the process high-water mark so far (it only grows),
so run the sizes in increasing order.

    python benchmarks/bench_geometry.py                        # 20k and 250k triangles
    python benchmarks/bench_geometry.py --triangles 1000000    # the 1M-triangle check
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _meshes import uv_sphere

from styletex_usd.bake import bake_texture
from styletex_usd.config import RenderConfig
from styletex_usd.fields.base import TextureField
from styletex_usd.geometry.cameras import orbit_cameras
from styletex_usd.geometry.raycast import RayCaster
from styletex_usd.geometry.uv_unwrap import ensure_uvs


class PositionColor(TextureField):
    def forward(self, positions, uv):
        return (positions + 1.0) / 2.0


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def sphere_with(triangles: int):
    # A lat-long sphere of r rings and 2r segments has about 4 r^2 triangles.
    rings = max(4, round(np.sqrt(triangles / 4.0)))
    return uv_sphere(rings, 2 * rings)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triangles", type=int, nargs="+", default=[20_000, 250_000])
    parser.add_argument("--render", type=int, default=512, help="G-buffer resolution (square)")
    parser.add_argument("--bake", type=int, default=1024, help="texture resolution")
    args = parser.parse_args()
    print(f"{'triangles':>10} {'xatlas s':>9} {'rays/view':>10} {'cast s/view':>11} {'bake s':>7} {'peak MiB':>9}")
    for count in args.triangles:
        mesh = sphere_with(count)
        t0 = time.perf_counter()
        mesh = ensure_uvs(mesh)
        t_uv = time.perf_counter() - t0
        cameras = orbit_cameras(mesh, RenderConfig(views=4), args.render, seed=0)
        caster = RayCaster(mesh)
        t0 = time.perf_counter()
        for cam in cameras:
            caster.gbuffer(cam)
        t_cast = (time.perf_counter() - t0) / len(cameras)
        t0 = time.perf_counter()
        bake_texture(PositionColor(), mesh, args.bake, 8)
        t_bake = time.perf_counter() - t0
        print(
            f"{mesh.triangle_count:>10} {t_uv:>9.2f} {args.render**2:>10} {t_cast:>11.3f} "
            f"{t_bake:>7.2f} {peak_mib():>9.0f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
