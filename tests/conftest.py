"""Shared pytest fixtures.

``tiny_models_root``: tiny random StyleTex components (SD1.5 block structure, seeded) saved once per
session in the hub repos' layouts, ``ROOT/<org>/<repo>/...`` -- what ``--models ROOT`` expects.
``tiny_components``: those components loaded back through the real loader, on the CPU.
Tests must not modify either (a test that changes the style layer scales restores them); a test that
needs a variant copies the root under its own tmp_path.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# The tests that call torch directly (guidance, fields, optimiser) run in this process with one
# intra-op thread: on the shared 2-core machines two torch threads spin against each other and the
# other processes (the embedded-loss tests take 12.5 s with 2 threads and 4.2 s with 1, at load 1;
# a tiny UNet + 2 ControlNets forward measured 3-12 s vs 0.33 s at load 11). Only this process: the
# environment is left alone, so every `styletex-usd` process a test starts runs at the machine's
# default thread count, as users' do, and a result that depended on it would show (the determinism
# tests also start nodes with explicit thread counts). STYLETEX_TEST_THREADS overrides.
_THREADS = int(os.environ.get("STYLETEX_TEST_THREADS", "1"))

# A developer's shared result cache must not change what a test sees (a test that wants one passes
# --cache itself); nor may the tests fill it.
os.environ.pop("STYLETEX_CACHE", None)


def pytest_configure(config) -> None:
    import torch

    torch.set_num_threads(_THREADS)


# Property tests explore new examples on a developer's machine, but CI must give the same verdict
# for the same commit: there Hypothesis runs derandomized (examples derived from the test itself).
try:
    from hypothesis import settings as _hypothesis_settings

    _hypothesis_settings.register_profile("ci", derandomize=True, print_blob=True)
    if os.environ.get("CI"):
        _hypothesis_settings.load_profile("ci")
except ImportError:  # hypothesis is a test extra
    pass


@pytest.fixture(scope="session")
def tiny_models_root(tmp_path_factory) -> Path:
    pytest.importorskip("diffusers")
    from styletex_usd.guidance.styletex.random_init import save_random_components
    from styletex_usd.guidance.styletex.spec import ModelSpec

    root = tmp_path_factory.mktemp("tiny_models")
    save_random_components(root, "tiny", ModelSpec(), seed=0)
    return root


@pytest.fixture(scope="session")
def tiny_components(tiny_models_root):
    from styletex_usd.guidance.styletex.models import load_components
    from styletex_usd.guidance.styletex.spec import ModelSpec

    return load_components(ModelSpec(), models_dir=tiny_models_root, device="cpu", dtype="auto")
