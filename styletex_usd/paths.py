"""Where the data the package ships is: presets (``pipelines/``) and schemas (``schemas/``).

People edit them in the repository's top-level folders ``pipelines/`` and ``schemas/`` (the design
card's layout). ``pyproject.toml`` maps those folders into the package as ``styletex_usd.pipelines``
and ``styletex_usd.schemas`` (setuptools ``package-dir``): a wheel carries them inside
``styletex_usd/``, and an editable install finds them where they are edited. Either way they are
found through ``importlib.resources``, never by a path relative to this file, so an installed
package needs no checkout. User presets are still given by path (``--preset my.toml``).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def _data_dir(package: str) -> Path:
    root = files(package)
    # The USD plugin and the presets are read as files: the package must be installed as files
    # (every pip install is), not imported from a zip archive.
    if not isinstance(root, Path):
        raise RuntimeError(f"{package} is not installed as plain files ({root!r}); reinstall styletex-usd with pip")
    return root


PIPELINES_DIR = _data_dir("styletex_usd.pipelines")
SCHEMAS_DIR = _data_dir("styletex_usd.schemas")
