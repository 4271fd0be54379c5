"""Sampled-data control (spec §8): tune_theta keeps the loop resolved and inside (2.24) at every rate."""

from __future__ import annotations


from pinrobust.studies import sampled_data_study


def test_tuned_theta_stays_within_the_bound_at_every_rate(ur5):
    rows = sampled_data_study(ur5, scale=(0.7, 1.3), rates=(1000.0, 2000.0, 5000.0, 10000.0),
                              duration=1.0, dt=2e-5, rules=("tuned",))
    assert [r.rate_hz for r in rows] == [1000.0, 2000.0, 5000.0, 10000.0]
    for r in rows:
        assert r.gain_step <= 0.5, r  # the rate resolves the boundary layer
        assert r.within_bound, r  # |e(t)| ≤ (2.24) at every step
        assert r.max_component_ratio <= 1.0, r  # and per joint (Remark 3.2)
    # a faster rate supports a smaller θ, hence a tighter guarantee
    bounds = [r.ultimate_bound for r in rows]
    assert bounds == sorted(bounds, reverse=True)


def test_default_theta_at_1khz_is_flagged_unresolved(ur5):
    (row,) = sampled_data_study(ur5, scale=(0.7, 1.3), rates=(1000.0,), duration=0.3, dt=1e-4, rules=("default",))
    assert row.gain_step > 0.5 * 100  # θ = 0.05 at 1 kHz: two orders of magnitude past the safe limit
