"""The ``pour-gym`` command line: one module per command, each adding its own parser."""

from __future__ import annotations

import argparse
import importlib
import sys

#: The commands, in the order ``pour-gym --help`` lists them (each a module of this package
#: with ``add_parser(subparsers)``, whose parser's ``func`` runs it).
COMMANDS = (
    "bench",
    "static",
    "sensor_error",
    "fit_kalman",
    "fit_flow",
    "evaluate",
    "report",
    "train",
    "benchmark",
    "distill",
    "record",
    "tune",
)


def build_parser() -> argparse.ArgumentParser:
    """The ``pour-gym`` parser with every command's subparser."""
    parser = argparse.ArgumentParser(prog="pour-gym", description="The ``pour-gym`` command line.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one ``pour-gym`` command; bad input exits with code 2 and one line."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # what a run's record names
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, FileExistsError) as err:
        # Bad input: one clear line, not a traceback.
        parser.exit(2, f"pour-gym {args.command}: error: {err}\n")


if __name__ == "__main__":
    sys.exit(main())
