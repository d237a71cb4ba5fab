"""Progress of a simulation or a static solve, for people watching (the CLI, the validation
suite, ``progress=True`` in the library).

A :class:`Progress` is a callable that receives the step dicts the solvers already report
(:func:`~cosserat_fem.dynamics.simulate`: ``time``, ``dt``, ``iterations``, ``converged``;
:func:`~cosserat_fem.static.solve_static`: ``load_factor``, ``iterations``, ``residuals``,
``converged``). On a terminal it draws a live bar with `rich` (simulated time out of t_end,
steps, the current dt, Newton iterations per step, cut-backs, wall time and ETA; a static solve
shows the load factor and the residual). On anything else (a CI log, a file, a sweep worker) it
writes one plain line every ``interval`` seconds and one at the end, with no control characters.
"""

from __future__ import annotations

import math
import sys
import time

__all__ = ["Progress", "as_progress"]


def _seconds(s):
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class Progress:
    """Shows how far a solve is; call it with every step dict, then :meth:`close`.

    t_end: simulated end time [T] (None for a static solve: the load factor goes to 1); label:
    a word in front of the line (e.g. the scenario); stream: where to write (default stderr);
    interval: seconds between plain lines on a non-terminal; live: force the terminal bar (True)
    or the plain lines (False), default: whether ``stream`` is a terminal; clock: a function
    returning seconds (for tests); last_line: whether :meth:`close` writes a closing line in
    plain mode (the validation suite logs each run itself).
    """

    def __init__(
        self, t_end=None, *, label="", stream=None, interval=5.0, live=None, clock=time.monotonic, last_line=True
    ):
        self.stream = stream if stream is not None else sys.stderr
        self.t_end = t_end
        self.label = label
        self.interval = float(interval)
        self.clock = clock
        self.start = clock()
        self._printed = self.start
        self.steps = 0  # accepted steps
        self.cutbacks = 0  # rejected attempts (a cut step, a failed load step)
        self.iterations = 0
        self.value = 0.0  # simulated time or load factor reached
        self.dt = float("nan")
        self.residual = float("nan")
        self.static = t_end is None
        self.closed = False
        self.last_line_on_close = last_line
        if live is None:
            live = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar = self._rich() if live else None

    # -- what it shows ---------------------------------------------------------------------
    @property
    def total(self):
        return 1.0 if self.static else float(self.t_end)

    def fraction(self):
        return min(1.0, self.value / self.total) if self.total > 0 else 1.0

    def eta(self):
        f = self.fraction()
        elapsed = self.clock() - self.start
        return elapsed * (1 - f) / f if f > 0 else float("nan")

    def text(self):
        """The state in one line of plain text."""
        wall = self.clock() - self.start
        per_step = self.iterations / max(self.steps + self.cutbacks, 1)
        if self.static:
            head = f"load factor {self.value:.3g}/1"
            tail = f"residual {self.residual:.2e}"
        else:
            head = f"t = {self.value:.4g}/{self.total:g} ({100 * self.fraction():.0f} %)"
            tail = f"dt {self.dt:.3g}"
        return (
            f"{self.label + ': ' if self.label else ''}{head}  steps {self.steps}  {tail}  "
            f"Newton {per_step:.1f}/step  cut-backs {self.cutbacks}  wall {_seconds(wall)}  ETA {_seconds(self.eta())}"
        )

    # -- the step callback -----------------------------------------------------------------
    def __call__(self, step):
        converged = step.get("converged", True)
        self.iterations += int(step.get("iterations", 0) or 0)
        residuals = step.get("residuals") or []
        if residuals:
            self.residual = float(residuals[-1])
        if converged:
            self.steps += 1
            if "time" in step:
                self.value = float(step["time"])
            elif "load_factor" in step:
                self.value = float(step["load_factor"])
        else:
            self.cutbacks += 1
        if "dt" in step:
            self.dt = float(step["dt"])
        self._show()

    def _show(self, final=False):
        if self.closed:
            return
        if self._bar is not None:
            progress, task = self._bar
            progress.update(task, completed=self.fraction(), info=self.text())
            return
        now = self.clock()
        if final or now - self._printed >= self.interval:
            self._printed = now
            self.stream.write(f"progress: {self.text()}\n")
            self.stream.flush()

    def close(self):
        """The last line (plain mode) or the finished bar (terminal); idempotent."""
        if self.closed:
            return
        self._show(final=self.last_line_on_close)
        if self._bar is not None:
            self._bar[0].stop()
        self.closed = True

    def _rich(self):
        from rich.console import Console
        from rich.progress import BarColumn, TextColumn
        from rich.progress import Progress as Bar

        bar = Bar(
            BarColumn(bar_width=24),
            TextColumn("{task.fields[info]}"),
            console=Console(file=self.stream),
            transient=False,
            refresh_per_second=4,
        )
        task = bar.add_task("", total=1.0, info=self.text())
        bar.start()
        return bar, task


def as_progress(progress, t_end=None, *, label=""):
    """The ``progress`` argument of the solvers as (callable or None, owned): True makes a
    :class:`Progress` on stderr (owned: the caller closes it), a callable is used as it is,
    None or False is no progress."""
    if progress is True:
        return Progress(t_end, label=label), True
    if progress is None or progress is False:
        return None, False
    if not callable(progress):
        from .errors import SolverError

        raise SolverError(f"progress must be True, False, None or a callable receiving step dicts, got {progress!r}")
    return progress, False
