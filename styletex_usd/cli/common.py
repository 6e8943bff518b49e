"""What every command shares: turning project errors into one line and an exit code."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import typer

from ..console import Output
from ..errors import EXIT_INTERNAL, StyleTexError


@contextlib.contextmanager
def handle_errors(out: Output, debug: bool) -> Iterator[None]:
    """Print a StyleTexError as one line and exit with its code; anything else is a bug: one line
    too, exit 3, with the traceback only under --debug (which also shows USD's own diagnostics)."""
    if debug:
        from ..scene.stage_io import echo_usd_diagnostics

        echo_usd_diagnostics()
    try:
        yield
    except StyleTexError as exc:
        if debug:
            out.console.print_exception()
        out.error(str(exc))
        raise typer.Exit(exc.exit_code) from None
    except KeyboardInterrupt:
        out.error("interrupted; finished objects are kept, run the same command again to resume.")
        raise typer.Exit(130) from None
    except typer.Exit:
        raise
    except Exception as exc:  # noqa: BLE001 - the last line of defence for the user
        if debug:
            out.console.print_exception()
        hint = "the traceback is above" if debug else "rerun with --debug for the traceback"
        what = " ".join(str(exc).split())  # one line, whatever the exception says
        out.error(f"internal error: {type(exc).__name__}: {what} ({hint} and report it)")
        raise typer.Exit(EXIT_INTERNAL) from None
    finally:
        if debug:  # a command run in-process (tests, an embedding tool) leaves the next one quiet
            echo_usd_diagnostics(False)
