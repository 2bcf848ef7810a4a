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
    s.add_argument("--cup", default=None, help="cup: blue (default), text or patterned")
    s.add_argument("--frames", type=int, default=200, help="frames to measure")
    s.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    s.add_argument(
        "--empty",
        action="store_true",
        help="instead: empty cups at rest (every cup unless --cup is given), the noise the "
        "pipeline's 'liquid present' test is set from, and its false detections",
    )
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.static import empty_table, print_empty, print_table, static_error

    liquids = args.liquid or ["water", "milk"]
    if args.empty:
        cups = [args.cup] if args.cup else ["blue", "text", "patterned"]
        print_empty(empty_table(liquids, cups, args.frames, args.seed))
        return 0
    cup = args.cup or "blue"
    results = [static_error(liq, args.height, cup, args.frames, args.seed) for liq in liquids]
    print_table(results)
    return 0
