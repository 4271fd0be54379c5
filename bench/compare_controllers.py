"""Controller comparison (the report's conclusion): PD + gravity, computed torque, sliding mode,
high gain and Ha–Gilbert on the same robot, model error, control rate and torque budget.

    python bench/compare_controllers.py [--quick] [--out DIR]

(also ``pinrobust compare``). Writes comparison.md, comparison.json and comparison.png into a new
``./pinrobust-compare-<date>-<time>`` folder, or into ``--out`` (``--out bench/results`` refreshes
the checkout's tables).
"""

import argparse

from pinrobust.studies import fresh_out, prepare_out, run_comparison

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="reduced grid (UR5, two error levels, two rates)")
    parser.add_argument("--out", help="results folder (default: a new ./pinrobust-compare-<date>-<time>)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s]")
    args = parser.parse_args()
    out = prepare_out(args.out or fresh_out("compare"))
    run_comparison(out, quick=args.quick, duration=args.duration, progress=True)
    print(f"results in {out}")
