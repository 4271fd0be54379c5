"""Identification on data nobody tuned to: coverage of the confidence set, the guarantee on the true plant, tightening.

    python bench/identification.py [--trials N] [--quick] [--out DIR]

For the UR5 (current-based effort, 0.2 % noise) and the Panda (joint torque sensors, 0.05 %), draws ``--trials``
true plants (masses, inertias, centres of mass, a payload, friction), logs a designed 60 s excitation on each,
identifies, and reports the fraction of trials whose true parameters are in the 0.90 / 0.95 / 0.99 sets, the
identified law on the first five plants (continuous, zero-order hold, sampled-data law at 1 kHz) and the 1 kHz
guarantee against the a-priori ×[0.8, 1.4] set (``pinrobust.studies.run_identification_campaign``). Writes
identification.json and identification.md into a new ``./pinrobust-identification-<date>-<time>`` folder, or
into ``--out`` (``--out bench/results`` refreshes the checkout's table). 50 trials take about 15 minutes on a
2-core machine.
"""

import argparse

from pinrobust.studies import Progress, fresh_out, prepare_out, run_identification_campaign

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50, help="true plants per robot (default 50)")
    parser.add_argument("--quick", action="store_true", help="smoke run: 3 trials, 1 with the guarantee runs")
    parser.add_argument("--out", help="results folder (default: a new ./pinrobust-identification-<date>-<time>)")
    args = parser.parse_args()
    out = prepare_out(args.out or fresh_out("identification"))
    trials, guaranteed = (3, 1) if args.quick else (args.trials, 5)
    run_identification_campaign(out, trials=trials, guarantee_trials=guaranteed, progress=Progress("identification", unit="trial"))
    print(f"results in {out} (identification.md, identification.json)")
