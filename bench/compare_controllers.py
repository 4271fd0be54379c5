"""Controller comparison (the report's conclusion): PD + gravity, computed torque, sliding mode,
high gain and Ha–Gilbert on the same robot, model error, control rate and torque budget.

    python bench/compare_controllers.py [--quick] [--out bench/results]

(also ``pinrobust compare``). Writes comparison.md, comparison.json and comparison.png.
"""

import argparse

from pinrobust.studies import run_comparison

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="reduced grid (UR5, two error levels, two rates)")
    parser.add_argument("--out", default="bench/results", help="results folder")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s]")
    args = parser.parse_args()
    run_comparison(args.out, quick=args.quick, duration=args.duration)
