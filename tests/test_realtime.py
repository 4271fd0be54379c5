"""The fixed-rate loop: counts, stopping, overrun accounting (no timing thresholds)."""

from __future__ import annotations

import gc
import time

import numpy as np
import pytest

import pinrobust as pr
from pinrobust.realtime import RealTimeLoop


def test_catch_up_runs_every_scheduled_time_in_order():
    # with catch-up no start is dropped, so cycle k is always scheduled at k / rate,
    # however loaded the machine is (a late cycle only shows as lateness)
    seen = []
    stats = RealTimeLoop(2000.0, lambda k, t: seen.append((k, t)), catch_up=True).run(cycles=200)
    assert stats.cycles == 200 and stats.skipped == 0 and [k for k, _ in seen] == list(range(200))
    np.testing.assert_allclose([t for _, t in seen], np.arange(200) / 2000.0, atol=1e-9)  # ns grid
    assert stats.hist_counts.sum() == 200
    assert stats.duration_us.shape == stats.lateness_us.shape == (200,)
    assert np.all(stats.lateness_us >= 0)  # never starts early


def test_skipping_keeps_times_on_the_grid_and_counts_every_dropped_start():
    # without catch-up a preempted cycle (a shared CI machine) drops starts: the scheduled
    # times then jump, but stay on the k / rate grid, and the jumps add up to `skipped`
    seen = []
    stats = RealTimeLoop(2000.0, lambda k, t: seen.append((k, t))).run(cycles=200)
    slots = np.array([t for _, t in seen]) * 2000.0
    np.testing.assert_allclose(slots, np.round(slots), atol=1e-6)
    gaps = np.diff(np.round(slots).astype(int))
    assert slots[0] == 0 and np.all(gaps >= 1)
    assert int((gaps - 1).sum()) == stats.skipped
    assert [k for k, _ in seen] == list(range(200))


def test_callback_returning_false_stops():
    stats = RealTimeLoop(5000.0, lambda k, t: k < 9).run(cycles=100)
    assert stats.cycles == 10


def test_a_callback_longer_than_the_period_always_overruns():
    # 1 kHz loop, a callback that sleeps 2.5 ms: every cycle ends after the next start
    stats = RealTimeLoop(1000.0, lambda k, t: time.sleep(2.5e-3)).run(cycles=5)
    assert stats.cycles == 5 and stats.overruns == 5
    # without catch-up, missed starts are dropped: ≈ 2 per cycle, none after the last one
    assert stats.skipped >= 4
    assert np.all(stats.duration_us >= 2500)


def test_a_slow_cycle_drops_exactly_the_starts_it_missed():
    # cycle 3 takes 3.5 periods of a 200 Hz loop (5 ms): the starts it covers are dropped
    # and cycle 4 runs at the next free slot, at least 4 periods after cycle 3's
    seen = []

    def slow_once(k, t):
        seen.append(t)
        if k == 3:
            time.sleep(17.5e-3)

    stats = RealTimeLoop(200.0, slow_once).run(cycles=6)
    slots = np.round(np.array(seen) * 200.0).astype(int)
    assert stats.overruns >= 1 and stats.skipped >= 3
    assert slots[4] - slots[3] >= 4
    assert int((np.diff(slots) - 1).sum()) == stats.skipped


def test_gc_state_is_restored():
    assert gc.isenabled()
    stats = RealTimeLoop(2000.0, lambda k, t: None, disable_gc=True).run(cycles=5)
    assert stats.gc_disabled and gc.isenabled()


def test_controller_in_the_loop(ur5):
    law = pr.RobustTracking(ur5, uncertainty=pr.Uncertainty(0.2, 1.0))
    q, v, zero = np.array(ur5.q0), np.zeros(6), np.zeros(6)
    taus = []
    stats = RealTimeLoop(1000.0, lambda k, t: taus.append(law.torque(q, v, q, zero, zero, t))).run(cycles=20)
    assert stats.cycles == 20 and len(taus) == 20
    assert "20 cycles at 1000 Hz" in stats.summary()


@pytest.mark.parametrize(
    "kwargs, message",
    [(dict(rate_hz=0.0), "rate_hz must be > 0"), (dict(rate_hz=-5.0), "rate_hz must be > 0"),
     (dict(callback=3), "callback must be callable")],
)
def test_bad_arguments(kwargs, message):
    args = dict(rate_hz=100.0, callback=lambda k, t: None)
    args.update(kwargs)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
        RealTimeLoop(**args)


def test_run_needs_cycles_or_duration():
    loop = RealTimeLoop(100.0, lambda k, t: None)
    with pytest.raises(pr.exceptions.InvalidParameterError, match="exactly one of cycles or duration"):
        loop.run()
