"""A sweep's progress: one line per finished point, and an overall display of the points done,
running and failed with an ETA: a live bar (rich) on a terminal, plain lines at most every
``interval`` seconds otherwise (a log file, a batch job's output)."""

from __future__ import annotations

import math
import sys
import time

__all__ = ["SweepProgress"]


class SweepProgress:
    """total: the sweep's points; done: those finished before this start (not counted in the
    ETA); stream: where to write (default stderr); enabled: False for silence."""

    def __init__(self, total, *, done=0, failed=0, stream=None, enabled=True, interval=10.0):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.total, self.done, self.failed, self.running = total, done, failed, 0
        self.start_done = done
        self.start = time.perf_counter()
        self.interval = interval
        self._last = -math.inf
        self._live = None
        if enabled and hasattr(self.stream, "isatty") and self.stream.isatty():
            self._live = self._rich()

    def _rich(self):
        try:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
        except ImportError:
            return None
        bar = Progress(
            TextColumn("sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[running]} running, {task.fields[failed]} failed"),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=Console(file=self.stream),
            transient=False,
        )
        self._task = bar.add_task("sweep", total=self.total, completed=self.done, running=0, failed=self.failed)
        bar.start()
        return bar

    def eta(self):
        """Seconds left, from this start's pace (NaN before a point finished here)."""
        finished_here = self.done - self.start_done
        if finished_here <= 0:
            return math.nan
        elapsed = time.perf_counter() - self.start
        return elapsed / finished_here * (self.total - self.done)

    def message(self, text):
        """A line above the bar (the dashboard address, a point that finished)."""
        if not self.enabled:
            return
        if self._live is not None:
            self._live.console.print(text, highlight=False, markup=False)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def update(self, *, done=None, failed=None, running=None, force=False):
        if done is not None:
            self.done = done
        if failed is not None:
            self.failed = failed
        if running is not None:
            self.running = running
        if not self.enabled:
            return
        if self._live is not None:
            self._live.update(self._task, completed=self.done, running=self.running, failed=self.failed)
            return
        now = time.perf_counter()
        if force or now - self._last >= self.interval:
            self._last = now
            eta = self.eta()
            self.message(
                f"sweep: {self.done}/{self.total} done, {self.running} running, {self.failed} failed, "
                f"ETA {'?' if math.isnan(eta) else f'{eta:.0f} s'}"
            )

    def close(self):
        if self._live is not None:
            self._live.stop()
            self._live = None
