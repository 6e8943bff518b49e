"""The one console helper every command uses.

Human-readable output goes to stderr, so that ``--json`` leaves stdout holding exactly one JSON
object. On a terminal Rich draws progress bars and tables; elsewhere (farm logs, CI) the same events
are plain, timestamp-free lines that grep well.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from rich.console import Console


@dataclass
class Output:
    console: Console  # stderr, for people
    quiet: bool = False
    json_mode: bool = False

    @property
    def interactive(self) -> bool:
        return self.console.is_terminal and not self.quiet

    def info(self, message: str) -> None:
        if not self.quiet:
            self.console.print(message, highlight=False, markup=False)

    def warn(self, message: str) -> None:
        # Warnings are shown even with --quiet: they are about the user's data.
        self.console.print(f"warning: {message}", style="yellow", highlight=False, markup=False)

    def error(self, message: str) -> None:
        self.console.print(f"error: {message}", style="bold red", highlight=False, markup=False)

    def print_json(self, text: str) -> None:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()


def make_output(*, quiet: bool = False, json_mode: bool = False) -> Output:
    console = Console(stderr=True, soft_wrap=True)
    return Output(console=console, quiet=quiet, json_mode=json_mode)
