"""The project's error types.

Every error a user can cause carries one line that names the file, prim or option and says how to fix
it, and the process exit code it maps to. The CLI prints ``str(error)`` and exits with ``exit_code``;
tracebacks are only shown with ``--debug``.
"""

from __future__ import annotations

EXIT_OK = 0  # every object done
EXIT_SOME_FAILED = 1  # some objects failed (the others are written and bound), or a plan is unfinished
EXIT_USAGE = 2  # bad usage or unreadable input: nothing was done
EXIT_INTERNAL = 3  # a bug: one line, and the traceback with --debug


class StyleTexError(Exception):
    """Base class: a problem the user can act on, reported as one line."""

    exit_code = EXIT_USAGE


class UsageError(StyleTexError):
    """A bad option or option value (names the option and the fix)."""


class InputError(StyleTexError):
    """Unreadable or unusable input: scene, style image, preset, manifest (names the file)."""


class OutputError(StyleTexError):
    """The output folder cannot be written, or writing would clobber a file we did not write."""


class ModelError(StyleTexError):
    """A diffusion model component is missing or unsafe to load (names the repo id and the fix)."""


class MeshError(StyleTexError):
    """One object cannot be textured (names the prim). Fails that object, not the run."""

    exit_code = 1
