"""``pour-gym sensor-error``: the sensor's error on the simulated liquid while it pours."""

from __future__ import annotations

import argparse

MODELS = ("particles", "flow")


def add_parser(sub) -> None:
    s = sub.add_parser(
        "sensor-error",
        help="the per-frame height's error while the stream lands and once settled",
        description="Scripted pours of a transparent and an opaque liquid, sensed every "
        "control step: measured minus true height while the stream lands and in the settled "
        "second after it, per optical class and liquid model (errors.csv, summary.md), and a "
        "figure of the depth crop of the surface the camera sees beside a flat disc.",
    )
    s.add_argument("--out", default="runs/sensor_error", help="folder for the files")
    s.add_argument(
        "--liquid-model",
        action="append",
        choices=MODELS,
        help="liquid model (repeatable; default both)",
    )
    s.add_argument("--no-figure", action="store_true", help="skip fig_surface.png")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.sensor_error import main

    print(main(args.out, tuple(args.liquid_model or MODELS), figure=not args.no_figure))
    return 0
