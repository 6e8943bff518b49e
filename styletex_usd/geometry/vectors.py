"""Cross products of many 3-vectors, for the triangle areas every mesh is measured by.

``np.cross`` spends most of a small mesh's time on its set-up (broadcasting, axis moves); this
computes each component with the very multiplications and subtraction ``np.cross`` makes for
3-vectors (``a1 * b2 - a2 * b1``, ...), so the values are the same to the bit, into the same
C-ordered (N, 3) array, so that a norm along its rows reduces them the same way.
"""

from __future__ import annotations

import numpy as np


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 3) float64 ``np.cross(a, b)`` of (N, 3) arrays."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty((len(a), 3), np.float64)
    np.subtract(a1 * b2, a2 * b1, out=out[:, 0])
    np.subtract(a2 * b0, a0 * b2, out=out[:, 1])
    np.subtract(a0 * b1, a1 * b0, out=out[:, 2])
    return out
