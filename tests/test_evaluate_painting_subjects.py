"""The shared paintings' subject boxes: well-formed, and found whole by the leakage detector where
the painting shows them (and only there)."""

from __future__ import annotations

import numpy as np
import pytest
from _paths import SHARED_DIR

from benchmarks.evaluate.imageops import resize
from benchmarks.evaluate.leakage import find_matches
from benchmarks.evaluate.painting_subjects import PAINTING_SUBJECTS, painting_subjects, subject_mask

PAINTINGS = SHARED_DIR / "styles" / "paintings"


def test_every_box_lies_in_the_image_and_has_a_name():
    assert set(PAINTING_SUBJECTS) == {
        "starry_night.jpg",
        "shipwreck.jpg",
        "the_scream.jpg",
        "woman-with-hat-matisse.jpg",
    }
    for subjects in PAINTING_SUBJECTS.values():
        assert len({s.name for s in subjects}) == len(subjects)
        for s in subjects:
            x0, y0, x1, y1 = s.box
            assert 0.0 <= x0 < x1 <= 1.0 and 0.0 <= y0 < y1 <= 1.0, s
    assert painting_subjects("/any/where/the_scream.jpg") == PAINTING_SUBJECTS["the_scream.jpg"]
    assert painting_subjects("ink.png") == ()


def test_the_subject_mask_covers_the_boxes():
    mask = subject_mask(PAINTING_SUBJECTS["woman-with-hat-matisse.jpg"], 80, 60)
    assert mask[5, 30] and mask[40, 25]  # the hat, the face
    assert not mask[70, 2]  # the lower left corner
    assert 0.2 < mask.mean() < 0.5


@pytest.mark.skipif(not PAINTINGS.is_dir(), reason=f"{PAINTINGS} is absent (the shared paintings)")
@pytest.mark.parametrize("name", sorted(PAINTING_SUBJECTS))
def test_the_detector_finds_each_subject_where_the_painting_shows_it(name):
    from styletex_usd.io.images import read_image_rgb

    image = read_image_rgb(PAINTINGS / name)
    h, w = image.shape[:2]
    small = resize(image, round(h * 192 / w), 192)  # the painting at a painted size
    subjects = [s for s in PAINTING_SUBJECTS[name] if s.size_in(small) * 192 >= 16]
    for subject in subjects[:3]:
        template, mask = subject.template(image)
        size = subject.size_in(small) * 192
        matches = find_matches(small, np.ones(small.shape[:2], bool), template, mask, size, factors=(1.0,))
        top, left, bottom, right = subject.pixels(*small.shape[:2])
        centre = ((top + bottom) / 2, (left + right) / 2)
        assert matches, subject.name
        best = max(matches, key=lambda m: m.score)
        assert best.score > 0.9, subject.name
        assert np.hypot(best.row - centre[0], best.col - centre[1]) < 0.1 * size, subject.name
