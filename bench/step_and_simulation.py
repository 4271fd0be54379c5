"""Control-step and simulation benchmarks: ratios to bare Pinocchio calls, latency, heap, RTF.

    python bench/step_and_simulation.py [--quick] [--out DIR]

(also ``pinrobust bench``). Writes results.json and results.md into a new
``./pinrobust-bench-<date>-<time>`` folder, or into ``--out`` (``--out bench/results`` refreshes
the checkout's tables).
"""

import argparse

from pinrobust.studies import fresh_out, prepare_out, run_benchmarks

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: fewer rounds (noisier)")
    parser.add_argument("--out", help="results folder (default: a new ./pinrobust-bench-<date>-<time>)")
    args = parser.parse_args()
    out = prepare_out(args.out or fresh_out("bench"))
    run_benchmarks(out, quick=args.quick)
    print(f"results in {out} (results.md, results.json)")
