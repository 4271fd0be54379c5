"""A fixed-rate loop for hardware users: deadlines, overruns and a latency histogram.

Python is not a real-time language; this helper makes a soft real-time loop as
good as the process allows and *measures* how good that was. Each cycle ``k``
is scheduled at ``t0 + k·h`` (absolute deadlines, so lateness does not
accumulate); the loop sleeps until shortly before the start and busy-waits on
``time.perf_counter_ns`` for the rest. It records each cycle's wake-up
lateness and callback duration into preallocated arrays: no allocation of its
own per cycle (the callback's allocations are its own business).

Example::

    loop = RealTimeLoop(rate_hz=1000.0, callback=lambda k, t: robot_io.step(law))
    stats = loop.run(duration=10.0)
    print(stats.summary())
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from .exceptions import InvalidParameterError

__all__ = ["RealTimeLoop", "LoopStats"]

Callback = Callable[[int, float], Optional[bool]]


@dataclass
class LoopStats:
    """What a :meth:`RealTimeLoop.run` achieved.

    Attributes:
        rate_hz: Requested rate [Hz].
        cycles: Cycles run.
        overruns: Cycles whose callback ended after the next cycle's start.
        skipped: Cycle starts dropped to catch up after overruns (``catch_up=False``);
            the scheduled times passed to the callback then jump by ``skipped`` periods in all.
        lateness_us: Per-cycle wake-up lateness (actual − scheduled start) [µs].
        duration_us: Per-cycle callback duration [µs].
        hist_edges_us: Edges of the callback-duration histogram [µs].
        hist_counts: Counts per histogram bin (last bin: ≥ last edge).
        gc_disabled: Whether the garbage collector was off during the loop.
    """

    rate_hz: float
    cycles: int
    overruns: int
    skipped: int
    lateness_us: np.ndarray
    duration_us: np.ndarray
    hist_edges_us: np.ndarray
    hist_counts: np.ndarray
    gc_disabled: bool

    def percentiles(self, which: str = "duration") -> dict:
        """p50, p99, p99.9 and max [µs] of ``"duration"`` or ``"lateness"``."""
        a = self.duration_us if which == "duration" else self.lateness_us
        if a.size == 0:
            return {"p50": math.nan, "p99": math.nan, "p99.9": math.nan, "max": math.nan}
        return {
            "p50": float(np.percentile(a, 50)),
            "p99": float(np.percentile(a, 99)),
            "p99.9": float(np.percentile(a, 99.9)),
            "max": float(a.max()),
        }

    def summary(self) -> str:
        d, late = self.percentiles("duration"), self.percentiles("lateness")
        return (
            f"{self.cycles} cycles at {self.rate_hz:g} Hz, {self.overruns} overruns, {self.skipped} skipped; "
            f"callback p50 {d['p50']:.1f} µs, p99 {d['p99']:.1f}, max {d['max']:.1f}; "
            f"wake-up lateness p50 {late['p50']:.1f} µs, p99 {late['p99']:.1f}, max {late['max']:.1f}; "
            f"GC {'off' if self.gc_disabled else 'on'}"
        )


class RealTimeLoop:
    """Run ``callback(k, t)`` at a fixed rate with deadline tracking.

    Args:
        rate_hz: Loop rate [Hz] (> 0).
        callback: Called as ``callback(k, t)`` with the cycle index and its
            scheduled time [s] from the loop start; returning ``False`` stops the loop.
        busy_wait_s: How long before a start the loop stops sleeping and spins [s].
        disable_gc: Turn the garbage collector off while the loop runs (it is
            restored afterwards), removing its pauses from the latency.
        catch_up: After an overrun, run the missed cycles back to back (True) or
            skip to the next future start (False, counted in ``skipped``).
        hist_edges_us: Histogram bin edges for callback durations [µs].
    """

    def __init__(
        self,
        rate_hz: float,
        callback: Callback,
        busy_wait_s: float = 2e-4,
        disable_gc: bool = True,
        catch_up: bool = False,
        hist_edges_us: Optional[np.ndarray] = None,
    ):
        if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
            raise InvalidParameterError(f"rate_hz must be > 0 [Hz], got {rate_hz!r}")
        if not callable(callback):
            raise InvalidParameterError(f"callback must be callable(k, t), got {type(callback).__name__}")
        if busy_wait_s < 0:
            raise InvalidParameterError(f"busy_wait_s must be ≥ 0 [s], got {busy_wait_s!r}")
        self.rate_hz = float(rate_hz)
        self.period_ns = int(round(1e9 / rate_hz))
        self.callback = callback
        self.busy_wait_ns = int(busy_wait_s * 1e9)
        self.disable_gc = disable_gc
        self.catch_up = catch_up
        self.hist_edges_us = (
            np.asarray(hist_edges_us, dtype=float)
            if hist_edges_us is not None
            else np.concatenate([[0.0], np.geomspace(1.0, 1e5, 51)])
        )

    def run(self, cycles: Optional[int] = None, duration: Optional[float] = None) -> LoopStats:
        """Run ``cycles`` cycles, or for ``duration`` [s]; returns the :class:`LoopStats`."""
        if (cycles is None) == (duration is None):
            raise InvalidParameterError("give exactly one of cycles or duration")
        n = int(cycles) if cycles is not None else int(math.ceil(duration * self.rate_hz))
        if n < 1:
            raise InvalidParameterError(f"the loop must run at least one cycle, got {n}")
        late = np.zeros(n, dtype=np.int64)
        dur = np.zeros(n, dtype=np.int64)
        clock = time.perf_counter_ns
        sleep = time.sleep
        period, spin = self.period_ns, self.busy_wait_ns
        callback = self.callback
        overruns = skipped = 0
        gc_was = gc.isenabled()
        if self.disable_gc:
            gc.disable()
        k = done = 0
        try:
            t0 = clock() + period  # first start one period from now
            while done < n:
                start = t0 + k * period
                now = clock()
                if start - now > spin:
                    sleep((start - now - spin) * 1e-9)
                while clock() < start:
                    pass
                t_in = clock()
                ret = callback(done, (start - t0) * 1e-9)
                t_out = clock()
                late[done] = t_in - start
                dur[done] = t_out - t_in
                done += 1
                k += 1
                if t_out > start + period:
                    overruns += 1
                    if not self.catch_up and done < n and ret is not False:
                        # drop the starts already past; only starts the loop would have run count
                        behind = (t_out - t0) // period + 1 - k
                        if behind > 0:
                            k += behind
                            skipped += behind
                if ret is False:
                    break
        finally:
            if self.disable_gc and gc_was:
                gc.enable()
        d_us = dur[:done] / 1e3
        counts = np.zeros(len(self.hist_edges_us), dtype=np.int64)
        idx = np.searchsorted(self.hist_edges_us, d_us, side="right") - 1
        np.add.at(counts, np.clip(idx, 0, len(counts) - 1), 1)
        return LoopStats(
            rate_hz=self.rate_hz,
            cycles=done,
            overruns=overruns,
            skipped=skipped,
            lateness_us=late[:done] / 1e3,
            duration_us=d_us,
            hist_edges_us=self.hist_edges_us,
            hist_counts=counts,
            gc_disabled=self.disable_gc,
        )
