"""Control-step and simulation benchmarks: ratios to bare Pinocchio calls, latency, heap, RTF.

    python bench/step_and_simulation.py [--quick] [--out bench/results]

(also ``pinrobust bench``). Writes results.json and results.md in the output folder.
"""

import argparse

from pinrobust.studies import run_benchmarks

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: fewer rounds (noisier)")
    parser.add_argument("--out", default="bench/results", help="results folder")
    args = parser.parse_args()
    run_benchmarks(args.out, quick=args.quick)
