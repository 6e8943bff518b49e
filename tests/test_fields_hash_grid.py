"""The hash-grid field against a naive per-point evaluation of the Instant-NGP encoding."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from styletex_usd.fields.hash_grid import HashGridConfig, HashGridField

# Small enough to be fast, large enough that coarse levels are dense and fine ones hashed.
SMALL = HashGridConfig(
    levels=5, features_per_level=2, log2_table_size=10, base_resolution=4, per_level_scale=2.0, hidden_width=16
)


def naive_encoding(field: HashGridField, point01: np.ndarray) -> np.ndarray:
    """Per point, per level, per corner, in plain Python integers (no vectorisation, no torch ops)."""
    cfg = field.config
    table_size = 2**cfg.log2_table_size
    out = []
    for level in range(cfg.levels):
        res = math.floor(cfg.base_resolution * cfg.per_level_scale**level)
        table = field.encoding.tables[level].detach().numpy().astype(np.float64)
        scaled = [c * res for c in point01]
        base = [min(max(math.floor(v), 0), res - 1) for v in scaled]
        frac = [scaled[k] - base[k] for k in range(3)]
        acc = np.zeros(cfg.features_per_level)
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    x, y, z = base[0] + dx, base[1] + dy, base[2] + dz
                    if (res + 1) ** 3 <= table_size:
                        row = x + y * (res + 1) + z * (res + 1) ** 2
                    else:
                        row = ((x * 1) ^ (y * 2654435761) ^ (z * 805459861)) % table_size
                    w = (
                        (frac[0] if dx else 1 - frac[0])
                        * (frac[1] if dy else 1 - frac[1])
                        * (frac[2] if dz else 1 - frac[2])
                    )
                    acc += w * table[row]
        out.append(acc)
    return np.concatenate(out)


def test_encoding_matches_naive_reference():
    field = HashGridField(SMALL, seed=3)
    # Larger random table entries so the comparison is not dominated by the tiny init.
    with torch.no_grad():
        for t in field.encoding.tables:
            t.uniform_(-1, 1, generator=torch.Generator().manual_seed(7))
    rng = np.random.default_rng(0)
    points = np.concatenate([rng.uniform(-1, 1, (6, 3)), [[1.0, 1.0, 1.0], [-1.0, -1.0, -1.0]]])
    unit = (points + 1) / 2
    got = field.encoding(torch.tensor(unit, dtype=torch.float32)).detach().numpy()
    for i, p in enumerate(unit):
        np.testing.assert_allclose(got[i], naive_encoding(field, p), rtol=1e-4, atol=1e-5)


def test_levels_both_dense_and_hashed_in_the_test_config():
    table = 2**SMALL.log2_table_size
    kinds = {(r + 1) ** 3 <= table for r in SMALL.level_resolutions()}
    assert kinds == {True, False}


def test_gradients_reach_table_and_mlp_and_output_is_a_color():
    field = HashGridField(SMALL, seed=0)
    pos = torch.rand((64, 3), generator=torch.Generator().manual_seed(1)) * 2 - 1
    rgb = field(pos, None)
    assert rgb.shape == (64, 3) and bool(((rgb > 0) & (rgb < 1)).all())
    rgb.sum().backward()
    assert all(t.grad is not None and t.grad.abs().sum() > 0 for t in field.encoding.tables)
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in field.mlp.parameters())


def test_seeded_init_is_reproducible_and_seed_dependent():
    a, b, c = HashGridField(SMALL, seed=5), HashGridField(SMALL, seed=5), HashGridField(SMALL, seed=6)
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    assert not torch.equal(a.mlp[0].weight, c.mlp[0].weight)


def test_paper_defaults():
    cfg = HashGridConfig()
    assert (cfg.levels, cfg.features_per_level, cfg.log2_table_size, cfg.base_resolution) == (16, 2, 19, 16)
    assert cfg.per_level_scale == pytest.approx(1.4473) and cfg.hidden_width == 64 and cfg.hidden_layers == 1
