"""What a run is doing, for a person watching: each stage, its elapsed time against its budget, numba compiling.

The library prints nothing. :func:`tenseg_sim.sim.simulation.run` takes an optional ``progress``
callable and calls it as ``progress(stage, done, total, unit)`` while a stage goes on
(:data:`tenseg_sim.motion.strategy.Progress`):

| stage | reported by | ``done`` / ``total``, ``unit`` |
| --- | --- | --- |
| ``"plan"`` | the end-effector planner | ``0`` / ``0`` (no budget) |
| ``"rollout"`` | the global strategy's rollout | steps taken / its step budget, ``"steps"`` |
| ``"motion plan"`` | the global strategy's joint-space planner | ``0`` / ``motion.wall_cap`` [s], ``"s"`` |
| ``"run"`` | the closed loop | simulated time / its time budget [s], ``"s simulated"`` |

A stage ends when another begins (``"motion plan"`` and ``"run"`` recur after a replan). Any
callable of that signature will do; :class:`StageReporter` is the command line's: on a terminal a
status line refreshed twice a second (the stage, what it has done of its budget, the elapsed wall
time, and whether numba is compiling), and when a stage ends one line with its time; in a log
(not a terminal) only the lines. A stage that compiled numba kernels for more than a second says
so: the first run after installation compiles them unless ``tenseg-sim warmup`` has
(:mod:`tenseg_sim.sim.warmup`).

Documentation: *Running* (``docs/running.md``, *Progress*).
"""

from __future__ import annotations

import shutil
import threading
import time
from typing import TextIO

from numba.core import event

#: What the status line says while numba compiles.
COMPILING = "compiling numba kernels (the first run after installing; cached for later runs)"
#: Least compile time of a stage that its line mentions [s].
NOTED_COMPILE = 1.0


class _CompileClock(event.Listener):
    """Wall time numba spent compiling (nested compilations counted once) [s]."""

    def __init__(self) -> None:
        self.depth, self.began, self.total = 0, 0.0, 0.0

    def on_start(self, ev: event.Event) -> None:
        if self.depth == 0:
            self.began = time.perf_counter()
        self.depth += 1

    def on_end(self, ev: event.Event) -> None:
        self.depth -= 1
        if self.depth == 0:
            self.total += time.perf_counter() - self.began

    @property
    def compiling(self) -> bool:
        return self.depth > 0


def _num(x: float) -> str:
    return f"{x:.0f}" if float(x).is_integer() else f"{x:.2f}"


class StageReporter:
    """The command line's progress callable (module docstring); a context manager.

    Args:
        stream: Where to write (the CLI: ``sys.stderr``).
        live: Keep a status line refreshed (for a terminal); else only one line per finished stage.
        interval: Refresh period of the status line [s].
    """

    def __init__(self, stream: TextIO, live: bool, interval: float = 0.5) -> None:
        self.stream, self.live, self.interval = stream, live, interval
        self.stage, self.done, self.total, self.unit = "", 0.0, 0.0, ""
        self.began = self.compiled_before = 0.0
        self.clock = _CompileClock()
        self.lock = threading.Lock()
        self.stopped = threading.Event()
        self.ticker = threading.Thread(target=self._tick, daemon=True)

    def __enter__(self) -> StageReporter:
        event.register("numba:compile", self.clock)
        if self.live:
            self.ticker.start()
        return self

    def __exit__(self, kind, value, traceback) -> None:
        self.close(finished=kind is None)

    def __call__(self, stage: str, done: float = 0.0, total: float = 0.0, unit: str = "") -> None:
        """Note that ``stage`` has done ``done`` of ``total`` ``unit`` (a new stage ends the one before)."""
        with self.lock:
            if stage != self.stage:
                self._end()
                self.stage, self.began, self.compiled_before = stage, time.perf_counter(), self.clock.total
            self.done, self.total, self.unit = done, total, unit

    def close(self, finished: bool = True) -> None:
        """End the current stage (its line only if ``finished``), stop the refresh, stop listening to numba."""
        self.stopped.set()
        if self.ticker.is_alive():
            self.ticker.join()
        with self.lock:
            if finished:
                self._end()
            elif self.live:
                self.stream.write("\r\x1b[K")
            self.stage = ""
        event.unregister("numba:compile", self.clock)

    def status(self) -> str:
        """The status line of the current stage."""
        elapsed = time.perf_counter() - self.began
        if self.unit == "s":
            text = f"{self.stage}: {elapsed:.1f} s of a {_num(self.total)} s cap"
        elif self.total:
            text = f"{self.stage}: {_num(self.done)}/{_num(self.total)} {self.unit}, {elapsed:.1f} s"
        else:
            text = f"{self.stage}: {elapsed:.1f} s"
        return f"tenseg-sim: {text}" + (f"; {COMPILING}" if self.clock.compiling else "")

    def summary(self) -> str:
        """The line of the current stage when it ends."""
        elapsed = time.perf_counter() - self.began
        parts = [f"cap {_num(self.total)} s"] if self.unit == "s" else (
            [f"{_num(self.done)} of {_num(self.total)} {self.unit}"] if self.total else [])
        compiled = self.clock.total - self.compiled_before
        if compiled >= NOTED_COMPILE:
            parts.append(f"{compiled:.1f} s of it compiling numba kernels, cached for later runs")
        return f"tenseg-sim: {self.stage} took {elapsed:.1f} s" + (f" ({'; '.join(parts)})" if parts else "")

    def _end(self) -> None:
        if self.stage:
            self.stream.write(("\r\x1b[K" if self.live else "") + self.summary() + "\n")
            self.stream.flush()

    def _tick(self) -> None:
        while not self.stopped.wait(self.interval):
            with self.lock:
                if self.stage:
                    width = shutil.get_terminal_size().columns - 1
                    self.stream.write("\r\x1b[K" + self.status()[:width])
                    self.stream.flush()
