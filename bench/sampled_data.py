"""Sampled-data study (spec §8): UR5, ±30 % link inertia, ZOH at 1, 2, 5, 10 kHz.

Achieved ultimate error vs the guaranteed bound (2.24), with the default θ and
with ``tune_theta`` for each rate. Writes sampled_data.md / .json in the results folder.

    python bench/sampled_data.py [--duration 3] [--out bench/results]
"""

import argparse

from pinrobust.studies import run_sampled_data

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s]")
    parser.add_argument("--out", default="bench/results", help="results folder")
    args = parser.parse_args()
    print(run_sampled_data(args.out, duration=args.duration, log=print))
