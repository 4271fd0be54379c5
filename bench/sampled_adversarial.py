"""Spec §9.2's measurement: the sampled law against joint-targeted adversaries.

    python bench/sampled_adversarial.py [--out DIR]

Writes sampled_adversarial.md / .json into a new ``./pinrobust-sampled-adversarial-<date>-<time>``
folder, or into ``--out`` (``--out bench/results`` refreshes the checkout's tables).
"""

import argparse

from pinrobust.studies import fresh_out, prepare_out
from pinrobust.studies.adversarial import run_joint_targeted

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="results folder (default: a new ./pinrobust-sampled-adversarial-<date>-<time>)")
    args = parser.parse_args()
    out = prepare_out(args.out or fresh_out("sampled-adversarial"))
    print(run_joint_targeted(str(out)))
    print(f"results in {out}")
