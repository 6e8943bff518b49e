"""How the commands print their tables (inspect's meshes, stylize's results, plan's tasks, models'
components): fitted to a terminal, at their own width in a log.

On a terminal Rich fits a table to the window, folding long cells. Piped, redirected or in CI there
is no window: Rich would assume 80 columns (or ``COLUMNS``) and fold every cell over many lines,
cutting prim paths into pieces that no longer grep. There each table is drawn as wide as its
content needs instead, so a row is one line (more only where a cell holds several lines of its own)
and no path or word is ever broken.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

#: Wide enough for any row; a table is measured within it, then drawn at its own width.
MEASURE_WIDTH = 1_000_000


def print_table(console: Console, table: Table) -> None:
    """``table`` on ``console``: as Rich fits it on a terminal, at its natural width elsewhere."""
    if console.is_terminal:
        console.print(table)
        return
    from rich.console import Console
    from rich.measure import Measurement

    natural = Measurement.get(console, console.options.update_width(MEASURE_WIDTH), table).maximum
    title = len(str(table.title or ""))
    # A console of its own, at that width; still a plain (colourless) log, without the spaces
    # that pad the title and the last column out to the table's width.
    log = Console(file=console.file, width=max(natural, title), color_system=None, highlight=False)
    with log.capture() as captured:
        log.print(table, crop=False)
    text = "\n".join(line.rstrip() for line in captured.get().splitlines())
    console.file.write(text + "\n")
    console.file.flush()
