"""``pour-gym fit-flow``: the reduced-order liquid fitted to the particle liquid."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    f = sub.add_parser(
        "fit-flow",
        help="fit the reduced-order liquid's constants against the particle liquid",
        description="Fit the flow liquid's discharge coefficient, viscous factor and head lag "
        "to scripted particle pours; prints how to make the result the packaged default.",
    )
    f.add_argument("--dry-run", action="store_true", help="print, do not write the file")
    f.add_argument("--out", default="flow.yml", help="where to write the fitted constants")
    f.add_argument(
        "--recordings",
        default="runs/fit_flow/recordings.npz",
        help="particle recordings: loaded if the file exists, else recorded and saved there",
    )
    f.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.fit_flow import main as fit_main

    fit_main(dry_run=args.dry_run, recordings=args.recordings, out=args.out)
    return 0
