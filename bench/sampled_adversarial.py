"""Spec §9.2's measurement: the sampled law against joint-targeted adversaries (writes bench/results)."""

import sys

from pinrobust.studies.adversarial import run_joint_targeted

print(run_joint_targeted(sys.argv[1] if len(sys.argv) > 1 else "bench/results"))
