"""The sampled law's proven certificate at 1, 2, 5 and 10 kHz, and a campaign of runs checked against it.

    python bench/sampled_certificate.py [--plants N] [--duration S] [--out DIR] [--velocity-noise V] [--position-noise P]

Writes sampled_certificate.md / .json into a new ``./pinrobust-sampled-certificate-<date>-<time>`` folder, or
into ``--out`` (``--out bench/results`` refreshes the checkout's tables). About 4 min with 50 plants on a
2-core machine. ``--velocity-noise V`` [rad/s at 1 kHz, scaled by 1 kHz/rate] proves each certificate for that
velocity measurement noise and feeds every run noise of that size (random and adversarial); ``--position-noise P``
[rad, the same at every rate] likewise for position noise; either writes ``sampled_certificate_noise.md`` / ``.json``.
"""

import argparse

from pinrobust.studies import fresh_out, prepare_out, run_certified_campaign

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plants", type=int, default=50, help="random plants of the declared set per rate")
    parser.add_argument("--duration", type=float, default=1.0, help="each run's length [s]")
    parser.add_argument("--half-width", type=float, default=0.05, help="the tube proof's cells [rad]")
    parser.add_argument("--rates", type=float, nargs="+", default=[1000.0, 2000.0, 5000.0, 10000.0], help="control rates [Hz]")
    parser.add_argument("--velocity-noise", type=float, default=0.0,
                        help="velocity measurement noise [rad/s] at 1 kHz (scaled by 1 kHz/rate; default 0: exact)")
    parser.add_argument("--position-noise", type=float, default=0.0,
                        help="position measurement noise [rad] at every rate (default 0: exact)")
    parser.add_argument("--out", help="results folder (default: a new ./pinrobust-sampled-certificate-<date>-<time>)")
    args = parser.parse_args()
    out = prepare_out(args.out or fresh_out("sampled-certificate"))
    print(run_certified_campaign(str(out), plants=args.plants, duration=args.duration, rates=args.rates,
                                 half_width=args.half_width, velocity_noise=args.velocity_noise,
                                 position_noise=args.position_noise))
    print(f"results in {out}")
