"""The control step at scale: generated chains of 3 to 64 joints and branched trees, ratios to bare Pinocchio.

    python bench/scale.py [--quick] [--out DIR]

Times Φ = I, Φ = Cholesky (each ‖Φ⁻¹‖ evaluation), Cholesky with the proven ψ̄_N(q, q̇), the sampled
law and MuJoCo's computed torque side by side with ``pin.crba`` + ``pin.nonLinearEffects`` on
``serial_chain(3, 12, 32, 64)``, Baxter, the Allegro hand and a generated dual-arm robot
(``pinrobust.studies.bench_scale``). Writes scale.json and scale.md into a new
``./pinrobust-scale-<date>-<time>`` folder, or into ``--out`` (``--out bench/results`` refreshes the
checkout's table). A full run takes about two minutes on a 2-core machine.
"""

import argparse

from pinrobust.studies import fresh_out, prepare_out, run_scale

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: fewer rounds and calls (noisier)")
    parser.add_argument("--out", help="results folder (default: a new ./pinrobust-scale-<date>-<time>)")
    args = parser.parse_args()
    out = prepare_out(args.out or fresh_out("scale"))
    run_scale(out, **(dict(rounds=3, calls=50) if args.quick else {}))
    print(f"results in {out} (scale.md, scale.json)")
