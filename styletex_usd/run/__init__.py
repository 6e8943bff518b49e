"""Stylize one scene: the library call behind ``styletex-usd stylize``, and the set-up every other
front end (``plan``, a farm task, the executors) shares.

Reads top to bottom as the steps of the method, one module per part:

``prepare_run`` (``prepared.py``, what every front end shares):

1. load the preset and check the options (``options.py``);
2. open the stage (read-only) and find every mesh to texture;
3. resolve each object's style and prompts, and load each distinct style image once;
4. build the guidance (its models are checked before anything is written), prepare the output
   folder, and encode each style once (ODCR for StyleTex), shared by all its objects;

then ``stylize_object`` per object (``objects.py``; ``texture_objects`` in ``workers.py``: side by
side in worker processes with ``--workers``, each object on one thread, so the bytes never depend on
it) and ``finish_run`` (``finish.py``):

5. UVs -> cameras -> G-buffers -> optimise a texture field -> bake -> write textures
   (``texture_object``), skipping objects whose result already exists (resume);
6. write the output layer over the untouched input, and the preview sheets when asked.

The stage is scanned once per command. Nothing here parses arguments or prints: the CLI does that,
through ``Reporter`` (``reporting.py``).
"""

from __future__ import annotations

import importlib
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names below are loaded on first use (see __getattr__)
    from ..results import RunSummary
    from .finish import finish_run, write_run_previews
    from .objects import object_key_of, object_seed, stylize_object, texture_object
    from .options import StylizeOptions, absolute_options, check_options, output_layer_path, with_content_guide
    from .prepared import OBJECTS_DIR, PreparedRun, StyleKey, choose_style_scale, prepare_run
    from .reporting import Reporter, SilentReporter
    from .workers import texture_objects

# Where each public name lives. Loaded on first use: a command that needs one part (``inspect``
# reads the style scale of ``prepared``) does not import the run's writers, workers and resume.
_HOME = {
    "finish_run": "finish",
    "write_run_previews": "finish",
    "object_key_of": "objects",
    "object_seed": "objects",
    "stylize_object": "objects",
    "texture_object": "objects",
    "StylizeOptions": "options",
    "absolute_options": "options",
    "check_options": "options",
    "output_layer_path": "options",
    "with_content_guide": "options",
    "OBJECTS_DIR": "prepared",
    "PreparedRun": "prepared",
    "StyleKey": "prepared",
    "choose_style_scale": "prepared",
    "prepare_run": "prepared",
    "Reporter": "reporting",
    "SilentReporter": "reporting",
    "texture_objects": "workers",
}


def __getattr__(name: str):
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


__all__ = [
    "OBJECTS_DIR",
    "PreparedRun",
    "Reporter",
    "SilentReporter",
    "StyleKey",
    "StylizeOptions",
    "absolute_options",
    "check_options",
    "choose_style_scale",
    "finish_run",
    "object_key_of",
    "object_seed",
    "output_layer_path",
    "prepare_run",
    "stylize",
    "stylize_object",
    "texture_object",
    "texture_objects",
    "with_content_guide",
    "write_run_previews",
]


def stylize(options: StylizeOptions, reporter: Reporter | None = None) -> RunSummary:
    """Texture every mesh of ``options.scene`` and write the output layer; returns the summary."""
    from . import finish, prepared, workers

    started = time.perf_counter()
    run = prepared.prepare_run(options, reporter)
    summary = finish.finish_run(run, workers.texture_objects(run, reporter))
    summary.seconds = time.perf_counter() - started
    return summary
