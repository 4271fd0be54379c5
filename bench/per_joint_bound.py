"""Theorem 3 (per-joint bounds, §13 of the draft certificate) against Theorem 2 on the UR5 and the light-wrist UR10.

    python bench/per_joint_bound.py [--robots ur5 ur10] [--rates 1000 2000 5000 10000] [--vertices N] [--interior N]
                                    [--duration S] [--out DIR]

For each robot and rate: Theorem 2's certificate proven over the tube, Theorem 3 on A6 estimated on a grid (exact
over the scaling set at each state), and runs from rest on the reference — vertex plants and interior ones —
checked at every integrator step against Theorem 3's transient. Writes per_joint_bound.md / .json into a new
``./pinrobust-per-joint-<date>-<time>`` folder, or into ``--out`` (``--out bench/results`` refreshes the checkout's
table). About 6 min on a 2-core machine with the defaults.
"""

import argparse
import logging

from pinrobust.studies import fresh_out, prepare_out
from pinrobust.studies import run_per_joint_study

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["ur5", "ur10"], help="robot names")
    parser.add_argument("--rates", type=float, nargs="+", default=[1000.0, 2000.0, 5000.0, 10000.0],
                        help="control rates [Hz]")
    parser.add_argument("--vertices", type=int, default=6, help="vertex plants per rate (all-low, all-high, random)")
    parser.add_argument("--interior", type=int, default=4, help="random interior plants per rate")
    parser.add_argument("--duration", type=float, default=2.0, help="each run's length [s]")
    parser.add_argument("--out", help="results folder (default: a new ./pinrobust-per-joint-<date>-<time>)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    logging.getLogger("pinrobust.studies.per_joint").setLevel(logging.INFO)  # progress, not the tube proofs' dumps
    out = prepare_out(args.out or fresh_out("per-joint"))
    print(run_per_joint_study(str(out), robots=args.robots, rates=args.rates, duration=args.duration,
                              vertices=args.vertices, interior=args.interior))
    print(f"results in {out}")
