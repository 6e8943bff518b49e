"""What a painter gives back (``Painting``: an object's textures and a few numbers) and the smallest
quilting block, shared by the painter of UV textures (``painter.py``) and of the one repeating
texture of a huge surface (``tileable.py``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: The smallest quilting block, in painting pixels: below it a block holds no structure to match.
MIN_BLOCK = 6


@dataclass
class Painting:
    rgb: np.ndarray  # (R, R, 3) float32 sRGB, row 0 = top, gutters padded: the first texture
    stats: dict[str, float] = field(default_factory=dict)
    # Every texture of the object's layout, in its order (one per UDIM tile); [rgb] for one texture.
    tiles: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.tiles:
            self.tiles = [self.rgb]
