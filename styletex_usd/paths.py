"""Where the project's data folders are: presets (``pipelines/``) and schemas (``schemas/``).

They live at the repository top level, beside the package (which is installed in editable mode), so
that users read and edit them where they are documented. ``STYLETEX_HOME`` can point elsewhere.
"""

from __future__ import annotations

import os
from pathlib import Path

PROJECT_ROOT = Path(os.environ.get("STYLETEX_HOME", Path(__file__).resolve().parents[1]))
PIPELINES_DIR = PROJECT_ROOT / "pipelines"
SCHEMAS_DIR = PROJECT_ROOT / "schemas"
EXAMPLES_DIR = PROJECT_ROOT / "examples"
