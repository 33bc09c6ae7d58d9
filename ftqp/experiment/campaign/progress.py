"""A campaign's progress (issue 16 §2): runs done / total, error rows, failed verdicts, runs per
minute and ETA; a rich bar on a terminal, a plain line every 10 % otherwise."""

from __future__ import annotations

import sys
import time


class Progress:
    """Runs done, errors, failed verdicts, runs per minute and ETA: a rich bar on a terminal,
    else a plain line at every 10 % (and at least every 30 s) and at the end."""

    def __init__(self, name: str, total: int, *, enabled: bool = True, stream=None):
        self.name, self.total, self.enabled = name, total, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.done = self.errors = self.failed = 0
        self.t0 = time.perf_counter()
        self._bar = None
        self._last_tenth, self._last_line = 0, self.t0  # the first line at 10 % (or after 30 s)

    def say(self, text: str) -> None:
        if self.enabled:
            if self._bar is not None:
                self._bar.console.print(text, highlight=False, markup=False)
            else:
                print(text, file=self.stream, flush=True)

    def start(self) -> None:
        self.t0 = self._last_line = time.perf_counter()
        if not self.enabled or self.total == 0:
            return
        isatty = getattr(self.stream, "isatty", None)
        if isatty is not None and isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self._bar = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[info]}"),
                TimeElapsedColumn(),
                console=Console(file=self.stream),
                transient=False,
            )
            self._bar.start()
            self._job = self._bar.add_task(self.name, total=self.total, info="")

    def rate(self) -> float:
        """Runs per minute so far (runs computed by this invocation)."""
        dt = time.perf_counter() - self.t0
        return 60.0 * self.done / dt if dt > 0 and self.done else 0.0

    def line(self) -> str:
        rate = self.rate()
        left = self.total - self.done
        eta = f"{left / rate:.1f} min" if rate > 0 else "?"
        return (
            f"{self.name}: {self.done}/{self.total} runs, {self.errors} errors, {self.failed} failed verdicts, "
            f"{rate:.1f} runs/min, ETA {eta if left else '0 min'}"
        )

    def update(self, rows: list[dict]) -> None:
        self.done += len(rows)
        self.errors += sum(1 for r in rows if r.get("error"))
        self.failed += sum(1 for r in rows if r.get("verdict") == "failed")
        if not self.enabled or self.total == 0:
            return
        if self._bar is not None:
            rate = self.rate()
            left = self.total - self.done
            info = f"{self.errors} error rows, {self.failed} failed, {rate:.1f} runs/min, ETA " + (
                f"{left / rate:.1f} min" if rate > 0 else "?"
            )
            self._bar.update(self._job, completed=self.done, info=info)
            return
        tenth = 10 * self.done // self.total
        now = time.perf_counter()
        if tenth > self._last_tenth or now - self._last_line >= 30 or self.done == self.total:
            self._last_tenth, self._last_line = tenth, now
            print(self.line(), file=self.stream, flush=True)

    def stop(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


__all__ = ["Progress"]
