"""The subjects of the shared paintings: what each one shows once, as named boxes.

A real painting is a painting *of something*: its brushwork belongs on the props, its subject
(the figure, the boats, the moon) never does. The leakage benchmark counts whole copies of each box
at the size the method paints it, as it counts the planted styles' figures; the vocabulary measure
(``vocabulary.py``) leaves out the cells of the style's 8x8 grid that lie mostly inside a box, since
a painter that keeps the subject out cannot draw on them.

Boxes are ``(left, top, right, bottom)`` in fractions of the image's width and height, drawn by eye
on the four public-domain paintings of the shared styles folder (``styles/paintings``, whose
``SOURCES.md`` names what is content in each) and checked on an overlay
(``benchmarks/painting_subjects.py --overlay DIR`` draws them). A box holds the whole subject with
a little of what is around it: the template a copy is matched with is the box's pixels, subject and
surroundings alike, as a copy carries both.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Subject:
    name: str
    box: tuple[float, float, float, float]  # left, top, right, bottom: fractions of width, height

    def pixels(self, height: int, width: int) -> tuple[int, int, int, int]:
        """(top, left, bottom, right) in pixels of an image of this size (bottom, right exclusive)."""
        x0, y0, x1, y1 = self.box
        top, left = int(np.floor(y0 * height)), int(np.floor(x0 * width))
        bottom, right = int(np.ceil(y1 * height)), int(np.ceil(x1 * width))
        return max(0, top), max(0, left), min(height, bottom), min(width, right)

    def template(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(crop (h, w, 3), mask (h, w) bool, all True): the image's pixels in the box."""
        top, left, bottom, right = self.pixels(*image.shape[:2])
        crop = np.ascontiguousarray(image[top:bottom, left:right])
        return crop, np.ones(crop.shape[:2], dtype=bool)

    def size_in(self, image: np.ndarray) -> float:
        """The box's larger side as a fraction of ``image``'s width (how the leakage bench sizes a
        figure: the style's width spans a known world size)."""
        height, width = image.shape[:2]
        top, left, bottom, right = self.pixels(height, width)
        return max(bottom - top, right - left) / width


#: File name (as in the shared ``styles/paintings`` folder) -> its subjects.
PAINTING_SUBJECTS: dict[str, tuple[Subject, ...]] = {
    "starry_night.jpg": (
        Subject("cypress", (0.11, 0.0, 0.37, 1.0)),
        Subject("moon", (0.80, 0.0, 1.0, 0.25)),
        Subject("village", (0.37, 0.68, 1.0, 1.0)),
        Subject("star 1", (0.18, 0.01, 0.27, 0.15)),
        Subject("star 2", (0.28, 0.23, 0.35, 0.34)),
        Subject("star 3", (0.65, 0.07, 0.76, 0.24)),
        Subject("star 4", (0.075, 0.41, 0.15, 0.54)),
        Subject("star 5", (0.27, 0.43, 0.41, 0.67)),
        Subject("star 6", (0.0, 0.39, 0.06, 0.50)),
    ),
    "shipwreck.jpg": (
        Subject("sailing boat", (0.60, 0.27, 0.90, 0.60)),
        Subject("burning wreck", (0.42, 0.22, 0.66, 0.53)),
        Subject("red-sailed boat", (0.09, 0.31, 0.20, 0.53)),
        Subject("wrecked hull", (0.0, 0.12, 0.41, 0.50)),
        Subject("boat with its crew", (0.18, 0.49, 0.47, 0.78)),
    ),
    "the_scream.jpg": (
        Subject("screaming figure", (0.38, 0.48, 0.64, 1.0)),
        Subject("bridge rail, left", (0.08, 0.42, 0.46, 0.70)),
        Subject("bridge rail, right", (0.58, 0.66, 0.97, 0.92)),
        Subject("two walkers", (0.0, 0.33, 0.11, 0.55)),
    ),
    "woman-with-hat-matisse.jpg": (
        Subject("hat", (0.08, 0.0, 0.82, 0.39)),
        Subject("face", (0.30, 0.36, 0.63, 0.57)),
        Subject("signature", (0.0, 0.0, 0.17, 0.035)),
    ),
}


def painting_subjects(style: str | Path) -> tuple[Subject, ...]:
    """The subjects recorded for a style image (by its file name); none for any other image."""
    return PAINTING_SUBJECTS.get(Path(style).name, ())


def subject_mask(subjects, height: int, width: int) -> np.ndarray:
    """(height, width) bool: inside any of the subjects' boxes."""
    mask = np.zeros((height, width), dtype=bool)
    for subject in subjects:
        top, left, bottom, right = subject.pixels(height, width)
        mask[top:bottom, left:right] = True
    return mask
