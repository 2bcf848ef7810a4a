"""The ``pour-gym`` command line."""

from __future__ import annotations

import argparse
import os
import sys


def _bench(args: argparse.Namespace) -> int:
    from pour_gym import bench

    parts = ["physics"] if args.part == "all" else [args.part]
    if "physics" in parts:
        bench.print_physics(bench.bench_physics(volume_ml=args.volume))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pour-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("bench", help="measure the speed of the simulation")
    b.add_argument("--part", choices=["all", "physics"], default="all")
    b.add_argument("--volume", type=float, default=400.0, help="initial volume, ml")
    b.set_defaults(func=_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    # One numba thread per process: scale with vector environments instead.
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
