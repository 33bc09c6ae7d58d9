"""Progress of long loops: a rich bar when stderr is a terminal, else a plain line at every 10 %
(a log stays readable: ``fig5: 30% (301/1001 steps, 0.4 s)``); off when ``enabled`` is false."""

from __future__ import annotations

import sys
import time


def progress(enabled: bool):
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = Console(stderr=True)
    if enabled and not console.is_terminal:
        return _Lines()
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        disable=not (enabled and console.is_terminal),
        transient=True,
    )


class _Lines:
    """Progress for a log (stderr not a terminal): a plain line at every 10 % of the steps,
    ``fig5: 30% (301/1001 steps, 0.4 s)``. The subset of rich's Progress that ``_loop`` uses."""

    def __enter__(self):
        self.t0, self.names, self.totals, self.done = time.perf_counter(), {}, {}, {}
        return self

    def __exit__(self, *exc) -> None:
        return None

    def add_task(self, description: str, total: int) -> int:
        job = len(self.names)
        self.names[job], self.totals[job], self.done[job] = description, max(1, int(total)), 0
        return job

    def update(self, job: int, completed: int) -> None:
        total = self.totals[job]
        tenth = min(10, 10 * completed // total)
        if tenth > self.done[job]:
            self.done[job] = tenth
            print(
                f"{self.names[job]}: {100 * completed // total}% ({completed}/{total} steps, "
                f"{time.perf_counter() - self.t0:.1f} s)",
                file=sys.stderr,
                flush=True,
            )


__all__ = ["progress"]
