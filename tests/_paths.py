"""Paths tests use. The third-party scenes live in ``../shared`` beside the checkout (as in CI);
``STYLETEX_SHARED`` points elsewhere."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DIR = Path(os.environ.get("STYLETEX_SHARED", REPO_ROOT.parent / "shared"))
SCENES_DIR = SHARED_DIR / "scenes" / "usd-wg"
EXAMPLES_DIR = REPO_ROOT / "examples"
