"""The one console helper every command uses.

Human-readable output goes to stderr, so that ``--json`` leaves stdout holding exactly one JSON
object. On a terminal Rich draws progress bars and tables; elsewhere (farm logs, CI) the same events
are plain, timestamp-free lines that grep well, written without Rich (which is only imported when a
table, a progress bar or a traceback is drawn).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console


@dataclass
class Output:
    quiet: bool = False
    json_mode: bool = False
    _console: Console | None = field(default=None, repr=False)

    @property
    def console(self) -> Console:
        """The Rich console on stderr, for people: made on first use."""
        if self._console is None:
            from rich.console import Console

            self._console = Console(stderr=True, soft_wrap=True)
        return self._console

    @property
    def interactive(self) -> bool:
        return self.console.is_terminal and not self.quiet

    def info(self, message: str) -> None:
        if not self.quiet:
            self._line(message)

    def warn(self, message: str) -> None:
        # Warnings are shown even with --quiet: they are about the user's data.
        self._line(f"warning: {message}", style="yellow")

    def error(self, message: str) -> None:
        self._line(f"error: {message}", style="bold red")

    def print_json(self, text: str) -> None:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()

    def _line(self, text: str, style: str | None = None) -> None:
        if self._console is not None or _stderr_is_terminal():
            self.console.print(text, style=style, highlight=False, markup=False)
        else:
            sys.stderr.write(text + "\n")
            sys.stderr.flush()


def _stderr_is_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced or closed stderr
        return False


def make_output(*, quiet: bool = False, json_mode: bool = False) -> Output:
    return Output(quiet=quiet, json_mode=json_mode)
