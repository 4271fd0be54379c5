"""Sampled-data study (spec §8): UR5, ±30 % link inertia, ZOH at 1, 2, 5, 10 kHz.

Achieved ultimate error vs the guaranteed bound (2.24), with the default θ and
with ``tune_theta`` for each rate. Writes sampled_data.md / .json into a new
``./pinrobust-sampled-data-<date>-<time>`` folder, or into ``--out`` (``--out bench/results``
refreshes the checkout's tables).

    python bench/sampled_data.py [--duration 3] [--out DIR]
"""

import argparse

from pinrobust.studies import fresh_out, prepare_out, run_sampled_data

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s]")
    parser.add_argument("--out", help="results folder (default: a new ./pinrobust-sampled-data-<date>-<time>)")
    args = parser.parse_args()
    out = prepare_out(args.out or fresh_out("sampled-data"))
    print(run_sampled_data(out, duration=args.duration, log=print))
    print(f"results in {out}")
