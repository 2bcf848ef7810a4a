"""``pour-gym static``: the paper's Table 1 in simulation."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    s = sub.add_parser(
        "static",
        help="the paper's Table 1: static height error at 60 mm",
        description="The paper's Table 1 in simulation: the height the pipeline measures of "
        "liquid at rest in a cup, raw and after Eq. 1, over many frames.",
    )
    s.add_argument("--liquid", action="append", help="liquid (repeatable; default water, milk)")
    s.add_argument("--height", type=float, default=60.0, help="true liquid height, mm")
    s.add_argument("--cup", default="blue", help="cup: blue, text or patterned")
    s.add_argument("--frames", type=int, default=200, help="frames to measure")
    s.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.static import print_table, static_error

    liquids = args.liquid or ["water", "milk"]
    results = [static_error(liq, args.height, args.cup, args.frames, args.seed) for liq in liquids]
    print_table(results)
    return 0
