"""Studies: what runs many simulations (or times them) and writes the results.

One module per study:

* :mod:`.sampled_data` — the sampled-data study (spec §8): zero-order hold at 1/2/5/10 kHz,
  achieved error vs (2.24) with a fixed θ and with ``tune_theta``
  (:func:`sampled_data_study`, :class:`SampledRow`, :func:`sampled_data_markdown`,
  :func:`run_sampled_data`; ``bench/sampled_data.py``).
* :mod:`.comparison` — the controller comparison: PD + gravity, computed torque, sliding mode,
  high gain and Ha–Gilbert under the same budget, and the sampled-data law at the ZOH rates
  (:func:`controller_comparison`, :func:`controllers_at`,
  :class:`ComparisonRow`, :func:`fair_gains`, :func:`comparison_markdown`, :func:`comparison_plot`,
  :func:`run_comparison`; ``pinrobust compare``, ``bench/compare_controllers.py``).
* :mod:`.benchmarks` — the speed measurements: control step, frame-position step, latency,
  heap, closed-loop simulation (:func:`measure_all`, ``bench_*``).
* :mod:`.benchmark_report` — their markdown report and :func:`run_benchmarks`, which measures
  and writes results.json / results.md (``pinrobust bench``, ``bench/step_and_simulation.py``).
* :mod:`.adversarial` — the sampled law against joint-targeted adversaries of the declared size
  (spec §9.2; :func:`joint_targeted_study`; ``bench/sampled_adversarial.py``).
* :mod:`.sampled_certificate` — the sampled law's proven certificate at several rates (the tube closed by
  iteration in :meth:`~pinrobust.SampledRobustTracking.certify`) and a campaign of runs checked against it
  (:func:`run_certified_campaign`; ``bench/sampled_certificate.py``).
* :mod:`.per_joint` — Theorem 3 (per-joint bounds, §13 of the draft) against Theorem 2 on estimated per-joint
  constants, with runs checked against it (:func:`grid_constants`, :func:`per_joint_study`,
  :func:`run_per_joint_study`; ``bench/per_joint_bound.py``).
* :mod:`.campaign` — campaigns: many true plants from an uncertainty set on local processes or
  a Dask cluster (:class:`CampaignSpec`, :class:`CampaignResult`, :func:`run_campaign`,
  :func:`run_one`, :func:`plant_seeds`).
* :mod:`.demo` — the demo: robust law (continuous, ZOH) vs computed torque on one perturbed
  plant (:class:`Demo`, :class:`DemoRuns`; ``pinrobust demo``).
* :mod:`.single_run` — the objects of one ``pinrobust simulate`` run (:func:`build_single_run`).
* :mod:`.output` — results folders: :func:`prepare_out` (checked before any work),
  :func:`write_atomic`, :func:`strict_row` (strict JSON).
* :mod:`.identification` — ``pinrobust excite`` and ``pinrobust identify`` (:func:`run_excitation`,
  :func:`run_identification`, :func:`guarantee_for`).
* :mod:`.identification_campaign` — identification on data nobody tuned to: coverage, the guarantee on
  the true plant, tightening (:func:`run_identification_campaign`; ``bench/identification.py``).

Everything listed is importable from :mod:`pinrobust.studies` itself. The two identification modules and
the certificate studies are imported on first use (they load scipy's optimisers and statistics, or the tube
proof, which no other command needs):
``from pinrobust.studies import run_identification_campaign`` works, ``import pinrobust.cli`` stays fast.
"""

import importlib

from . import adversarial, benchmark_report, benchmarks, campaign, comparison, demo, output, sampled_data, single_run
from .adversarial import *  # noqa: F403
from .benchmark_report import *  # noqa: F403 (each module's __all__ is the package's)
from .benchmarks import *  # noqa: F403
from .campaign import *  # noqa: F403
from .comparison import *  # noqa: F403
from .demo import *  # noqa: F403
from .output import *  # noqa: F403
from .sampled_data import *  # noqa: F403
from .single_run import *  # noqa: F403

__all__ = [
    name
    for module in (sampled_data, adversarial, comparison, benchmarks, benchmark_report, campaign, demo, single_run,
                   output)
    for name in module.__all__
]

#: Modules imported on first use of one of their names (module docstring).
LAZY_MODULES = ("identification", "identification_campaign", "sampled_certificate", "per_joint")


def __getattr__(name: str):
    """A name of a :data:`LAZY_MODULES` module, importing it then (PEP 562)."""
    for module_name in LAZY_MODULES:
        module = importlib.import_module(f".{module_name}", __name__)
        if name in module.__all__:
            return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
