"""``styletex-usd cache``: look after a shared result cache (``--cache DIR`` / ``$STYLETEX_CACHE``)."""

from __future__ import annotations

import typer

from . import options as opt

app = typer.Typer(
    help="Look after a shared result cache (what --cache or $STYLETEX_CACHE names).", no_args_is_help=True
)


def prune_command(
    cache: opt.CacheDir,
    max_size: opt.MaxSize = None,
    max_age: opt.MaxAge = None,
    json_out: opt.Json = False,
    quiet: opt.Quiet = False,
    debug: opt.Debug = False,
) -> None:
    """Remove entries of the cache CACHE until it fits: unused for longer than --max-age, then the
    least recently used beyond --max-size. Safe while runs use the cache."""
    from ..console import make_output
    from .common import handle_errors

    out = make_output(quiet=quiet, json_mode=json_out)
    with handle_errors(out, debug):
        import json

        store, max_bytes, max_seconds = _open_for_prune(cache, max_size, max_age)
        report = store.prune(max_bytes=max_bytes, max_age_seconds=max_seconds)
        if json_out:
            out.print_json(json.dumps(report.__dict__ | {"cache": str(store.root)}, indent=2))
        else:
            out.info(
                f"removed {report.removed} entries ({_size(report.freed_bytes)}); kept {report.kept} "
                f"({_size(report.kept_bytes)}) in {store.root}"
            )


def _open_for_prune(cache, max_size, max_age):
    from ..errors import UsageError
    from ..io.cache import ResultCache, parse_age, parse_size

    if max_size is None and max_age is None:
        raise UsageError("cache prune: give --max-size (e.g. 20GB), --max-age (e.g. 30d), or both.")
    try:
        max_bytes = parse_size(max_size) if max_size is not None else None
    except ValueError:
        raise UsageError(f"--max-size {max_size}: give a size such as 20GB, 500MiB or 1.5T.") from None
    try:
        max_seconds = parse_age(max_age) if max_age is not None else None
    except ValueError:
        raise UsageError(f"--max-age {max_age}: give an age such as 30d, 12h, 90m or 2w.") from None
    store = ResultCache(cache)
    if not store.is_cache():
        raise UsageError(
            f"cache prune: @{store.root}@ is not a styletex-usd cache (no cache marker); nothing removed."
        )
    return store, max_bytes, max_seconds


def _size(count: int) -> str:
    for unit in ("B", "KB", "MB", "GB"):
        if count < 1000:
            return f"{count:.0f} {unit}" if unit == "B" else f"{count:.1f} {unit}"
        count /= 1000
    return f"{count:.1f} TB"


def register(main: typer.Typer) -> None:
    app.command("prune")(prune_command)
    main.add_typer(app, name="cache")
