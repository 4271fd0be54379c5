"""Sampled-data study (spec §8): UR5, ±30 % link inertia, ZOH at 1, 2, 5, 10 kHz.

Achieved ultimate error vs the guaranteed bound (2.24), with the default θ and
with ``tune_theta`` for each rate. Writes sampled_data.md / .json in the results folder.

    python bench/sampled_data.py [--duration 3] [--out bench/results]
"""

import argparse
import json
from pathlib import Path

import pinrobust as pr
from pinrobust.studies import sampled_data_study

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s]")
    parser.add_argument("--out", default="bench/results", help="results folder")
    args = parser.parse_args()
    robot = pr.load_robot("ur5")
    rows = sampled_data_study(robot, scale=(0.7, 1.3), duration=args.duration, log=print)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        f"UR5, body inertias ×[0.7, 1.3] (seed 0), proven r0 = 0.3, Φ = Cholesky, σ ± jω = −4 ± 4j, "
        f"ZOH, {args.duration} s, plant integrated with RK4 at dt = 10 µs. Ultimate = max |e| over the last third.",
        "",
        "| rate | θ | θ range | max gain × h | achieved ultimate |e| [rad] | guaranteed δ_H [rad] | max |e|/(2.24) | within (2.24) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.rate_hz / 1e3:g} kHz | {r.theta_rule} | {r.theta_min:.3g} … {r.theta_max:.3g} | {r.gain_step:.3g} | "
            f"{r.ultimate_error:.3g} | {r.ultimate_bound:.3g} | {r.max_ratio:.3g} | {'yes' if r.within_bound else 'NO'} |"
        )
    text = "\n".join(lines) + "\n"
    (out / "sampled_data.md").write_text(text)
    (out / "sampled_data.json").write_text(json.dumps([r.as_dict() for r in rows], indent=2))
    print(text)
