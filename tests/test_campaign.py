"""pinrobust.studies.campaign: campaigns over sampled plants, local processes or a Dask cluster, and their arguments."""

from __future__ import annotations

import numpy as np
import pytest

import pinrobust as pr
from pinrobust.studies.campaign import CampaignSpec, plant_seeds, run_campaign, run_one


@pytest.mark.slow
def test_campaign_counts_and_is_reproducible_whatever_the_workers(ur5):
    uset = pr.UncertaintySet(ur5, mass=(0.85, 1.15), inertia=(0.85, 1.15), viscous=(0.0, 0.2))
    unc = uset.bounds()
    ref = pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3)
    theta = pr.tune_theta(ur5, 1 / 1e-3, ref, unc, duration=0.4).theta
    spec = CampaignSpec(uset, unc, theta, duration=0.4, dt=1e-3, monitor_every=20)
    one = run_campaign(spec, n=100, seed=7, workers=1)
    two = run_campaign(spec, n=100, seed=7, workers=2)
    assert one.n == two.n == 100
    assert [r["seed"] for r in one.runs] == plant_seeds(7, 100)
    assert one.runs == two.runs  # identical results from 1 or 2 processes
    assert one.assumptions_held == 100 and one.bound_held == 100  # proven bounds: all must hold
    worst = one.worst[0]
    assert run_one(spec, worst["seed"]) == worst  # the worst case replays from its seed


def test_campaign_on_a_dask_cluster(ur5):
    distributed = pytest.importorskip("dask.distributed")
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1))
    unc = uset.bounds()
    theta = pr.tune_theta(ur5, 1 / 1e-3, pr.Sinusoid(np.array(ur5.q0), 0.3, 0.3), unc, duration=0.3).theta
    spec = CampaignSpec(uset, unc, theta, duration=0.3, dt=1e-3, monitor_every=50)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                                  processes=True) as cluster:
        remote = run_campaign(spec, n=12, seed=3, scheduler=cluster.scheduler_address, batch=3)
    local = run_campaign(spec, n=12, seed=3, workers=1)
    assert remote.runs == local.runs and "Dask scheduler tcp://127.0.0.1" in remote.workers


def test_campaign_arguments(ur5):
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1))
    spec = CampaignSpec(uset, uset.bounds(), 0.5)
    for kwargs, message in [
        (dict(workers=-1), r"workers must be ≥ 1 \(local processes; None = all cores\), got -1"),
        (dict(batch=0), r"batch must be ≥ 1 \(plants per task\)"),
        (dict(seed=-1), r"seed must be ≥ 0"),
        (dict(n=2.5), r"n must be an integer \(the number of plants\)"),
    ]:
        with pytest.raises(pr.exceptions.InvalidParameterError, match=message):
            run_campaign(spec, **{"n": 2, **kwargs})


def test_unreachable_dask_scheduler_fails_fast(ur5):
    pytest.importorskip("dask.distributed")
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1))
    spec = CampaignSpec(uset, uset.bounds(), 0.5)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"could not reach the Dask scheduler at 'tcp://127.0.0.1:9' within 1 s"):
        run_campaign(spec, n=1, scheduler="tcp://127.0.0.1:9", scheduler_timeout=1.0)


def test_campaign_reports_progress_per_batch_and_its_time(ur5):
    uset = pr.UncertaintySet(ur5, mass=(0.9, 1.1), inertia=(0.9, 1.1))
    spec = CampaignSpec(uset, uset.bounds(), 0.5, duration=0.02, dt=1e-3, monitor_every=10)
    calls = []
    result = run_campaign(spec, n=5, seed=1, workers=1, batch=2, progress=lambda done, n: calls.append((done, n)))
    assert calls == [(2, 5), (4, 5), (5, 5)]
    assert result.elapsed > 0 and result.summary().startswith("5 plants (1 local process, ")
    quiet = run_campaign(spec, n=5, seed=1, workers=1, batch=2, progress=False)
    assert quiet.runs == result.runs
    with pytest.raises(pr.exceptions.InvalidParameterError,
                       match=r"progress must be True \(a bar on a terminal\), False/None \(none\) or a callable"):
        run_campaign(spec, n=1, progress="yes")
