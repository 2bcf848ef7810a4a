"""``pour-gym fit-kalman``: the Kalman filter's R and q from simulated pours."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    k = sub.add_parser(
        "fit-kalman",
        help="fit the Kalman filter's R and q from simulated pours",
        description="Fit the Kalman filter's measurement noise R and process noise q from "
        "sensed particle pours; prints how to make the result the packaged default.",
    )
    k.add_argument("--dry-run", action="store_true", help="print, do not write the file")
    k.add_argument("--out", default="kalman.yml", help="where to write the fitted parameters")
    k.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.fit_kalman import main as fit_main

    fit_main(write=not args.dry_run, out_path=args.out)
    return 0
