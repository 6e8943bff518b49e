"""Draw the recorded subject boxes of the shared paintings (``benchmarks/evaluate/painting_subjects.py``)
over the images, with the vocabulary measure's 8x8 grid (cells left out as mostly subject are
darkened), to check the boxes by eye.

    python benchmarks/painting_subjects.py --overlay out/painting_subjects [--paintings DIR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # benchmarks.evaluate: the measures and scenes, not installed with the package
PAINTINGS = ROOT.parent / "shared" / "styles" / "paintings"
COLOURS = [(1.0, 0.1, 0.1), (0.1, 1.0, 0.2), (0.2, 0.5, 1.0), (1.0, 0.9, 0.1), (1.0, 0.2, 1.0), (0.1, 1.0, 1.0)]


def overlay(image: np.ndarray, subjects, *, grid: int = 8, thickness: int = 3) -> np.ndarray:
    """The image with the excluded grid cells darkened, the grid's lines and each box outlined."""
    from benchmarks.evaluate.vocabulary import style_cells

    out = np.asarray(image, np.float32).copy()
    h, w = out.shape[:2]
    cells = style_cells(h, w, subjects, grid=grid)
    for r in range(grid):
        for c in range(grid):
            if not cells.kept[r, c]:
                y0, y1, x0, x1 = cells.bounds(r, c)
                out[y0:y1, x0:x1] *= 0.45
    for k in range(1, grid):
        out[round(k * h / grid), :] = 1.0
        out[:, round(k * w / grid)] = 1.0
    for i, subject in enumerate(subjects):
        top, left, bottom, right = subject.pixels(h, w)
        colour = COLOURS[i % len(COLOURS)]
        t = thickness
        out[top : top + t, left:right] = colour
        out[max(top, bottom - t) : bottom, left:right] = colour
        out[top:bottom, left : left + t] = colour
        out[top:bottom, max(left, right - t) : right] = colour
    return out


def main(argv: list[str] | None = None) -> int:
    from benchmarks.evaluate.painting_subjects import PAINTING_SUBJECTS
    from styletex_usd.io.images import read_image_rgb, write_texture

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--overlay", type=Path, required=True, help="write one PNG per painting into this folder")
    parser.add_argument("--paintings", type=Path, default=PAINTINGS)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    for name, subjects in PAINTING_SUBJECTS.items():
        path = args.paintings / name
        if not path.is_file():
            print(f"{path}: not found, skipped", file=sys.stderr)
            continue
        image = read_image_rgb(path)
        target = args.overlay / (Path(name).stem + ".png")
        write_texture(target, overlay(image, subjects), "png")
        print(f"{target}: {', '.join(s.name for s in subjects)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
