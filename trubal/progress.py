"""A progress bar for long `Cycle` commands, on a terminal only.

``CycleProgress`` is the ``progress`` callable of a Session.  The Session calls
``start(total, targets, sim)`` before a Cycle, ``progress(done, total, sim)`` after each chunk
of steps (50 cycles, the history interval) and ``end()`` when the Cycle is over (done,
interrupted or failed).  The bar (rich) appears only once a Cycle has run for more than
``delay`` seconds, and only when the stream is a terminal: a batch run whose output goes to a
file or a pipe prints nothing extra.  It shows the cycles done, cycles per second, the time
left and the stress the servo controls (or the mean stress s0 when nothing is controlled),
tension positive as everywhere in trubal.  The bar is drawn on stderr and removed at the end.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn,
                           TextColumn, TimeRemainingColumn)
from rich.text import Text


def controlled_stress(sim, targets) -> str:
    """'S0 -9.87e+04 -> -1e+05' for each servo target, else the mean stress."""
    s = np.asarray(sim.scene.stress, dtype=float)
    values = {"S0": np.trace(s) / 3.0, "S1MS2": s[2, 2] - 0.5 * (s[0, 0] + s[1, 1]),
              "S11": s[0, 0], "S22": s[1, 1], "S33": s[2, 2]}
    if not targets:
        return f"s0 {values['S0']:.3g}"
    return "  ".join(f"{k} {values[k]:.3g} -> {v:.3g}" for k, v in targets.items()
                     if k in values)


class CycleProgress:
    def __init__(self, stream=None, delay: float = 1.0, force_terminal: bool | None = None):
        self.stream = stream or sys.stderr
        self.delay = delay
        self.enabled = force_terminal if force_terminal is not None else _isatty(self.stream)
        self._bar = None
        self._task = None
        self._t0 = None
        self._targets = {}
        self._start_cycle = 0

    # ----- the Session's protocol ---------------------------------------------------------
    def start(self, total, targets, sim):
        self.end()
        self._t0 = time.monotonic()
        self._targets = dict(targets or {})
        self._total = total

    def __call__(self, done, total, sim):
        if not self.enabled or self._t0 is None or total <= 0:
            return
        if self._bar is None:
            if time.monotonic() - self._t0 < self.delay or done >= total:
                return
            self._open(total)
        self._bar.update(self._task, completed=done,
                         stress=controlled_stress(sim, self._targets))

    def end(self):
        if self._bar is not None:
            self._bar.stop()
        self._bar = None
        self._task = None
        self._t0 = None

    # ----- drawing ------------------------------------------------------------------------
    def _open(self, total):
        console = Console(file=self.stream, force_terminal=True)
        self._bar = Progress(
            TextColumn("cycle"), BarColumn(), MofNCompleteColumn(), RateColumn(),
            TextColumn("left"), TimeRemainingColumn(), TextColumn("{task.fields[stress]}"),
            console=console, transient=True, refresh_per_second=8)
        self._task = self._bar.add_task("cycle", total=total, stress="")
        self._bar.start()


class RateColumn(ProgressColumn):
    """Cycles per second."""

    def render(self, task):
        speed = task.finished_speed or task.speed
        return Text(f"{speed:,.0f} cycles/s" if speed else "- cycles/s")


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
