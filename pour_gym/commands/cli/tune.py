"""``pour-gym tune``: a baseline's gains tuned off the grid; the loop delay calibrated."""

from __future__ import annotations

import argparse
import os


def add_parser(sub) -> None:
    t = sub.add_parser(
        "tune",
        help="tune the P-controller's gains off the evaluation grid",
        description="Tune a baseline's gains on the tuning pours (off the grid); "
        "--calibrate-latency chooses the loop delay instead (docs/fidelity.md).",
    )
    t.add_argument(
        "--agent",
        default="p-controller",
        help="p-controller, p-controller-rate or p-controller-lead",
    )
    t.add_argument("--liquid-model", default="flow", choices=["particles", "flow"])
    t.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes")
    t.add_argument("--out", default="p_controller.yml", help="where to write the gains")
    t.add_argument(
        "--calibrate-latency",
        action="store_true",
        help="choose the sensing latency at which the tuned paper controller "
        "over-pours opaque liquids by the paper's 2 mm",
    )
    t.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands import tune

    if args.calibrate_latency:
        tune.calibrate_latency(workers=args.workers, out=args.out, liquid_model=args.liquid_model)
        return 0
    tune.main(agent=args.agent, workers=args.workers, out=args.out, liquid_model=args.liquid_model)
    return 0
