"""``pour-gym record``: one pour as a three-panel video."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    rc = sub.add_parser(
        "record",
        help="one pour as a video: side view, depth crop, heights",
        description="One pour as a three-panel GIF or MP4: the scene from the side, the depth "
        "crop as the camera reports it, and the heights over time.",
    )
    rc.add_argument("--out", required=True, help="FILE.gif or FILE.mp4")
    rc.add_argument("--agent", default="p-controller", help="as for evaluate")
    rc.add_argument("--liquid", default=None, help="liquid (default: drawn)")
    rc.add_argument("--bottle", default=None, help="bottle (default: drawn)")
    rc.add_argument("--cup", default=None, help="cup (default: drawn)")
    rc.add_argument("--volume", type=float, default=None, help="initial volume, ml")
    rc.add_argument("--target", type=float, default=None, help="target height, mm")
    rc.add_argument("--prefill", type=float, default=0.0, help="initial cup height, mm")
    rc.add_argument("--liquid-model", default="flow", choices=["particles", "flow"])
    rc.add_argument("--seed", type=int, default=0, help="reset seed")
    rc.add_argument("--fps", type=float, default=10.0, help="frames per second of the video")
    rc.add_argument("--every", type=int, default=1, help="keep every n-th control step")
    rc.add_argument("--size", default="960x320", help="frame size WIDTHxHEIGHT, px")
    rc.add_argument("--max-seconds", type=float, default=60.0, help="longest recording, s")
    rc.set_defaults(func=run)


def _size(text: str) -> tuple[int, int]:
    try:
        size = tuple(int(x) for x in text.lower().split("x"))
        assert len(size) == 2 and min(size) >= 60
    except (ValueError, AssertionError):
        raise ValueError(f"--size must be WIDTHxHEIGHT (>= 60 px each), got {text!r}") from None
    return size


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.record import record

    task = {
        "liquid": args.liquid,
        "bottle": args.bottle,
        "cup": args.cup,
        "initial_volume_ml": args.volume,
        "target_height_mm": args.target,
        "initial_cup_height_mm": args.prefill,
    }
    res = record(
        args.out,
        agent=args.agent,
        task=task,
        liquid_model=args.liquid_model,
        seed=args.seed,
        fps=args.fps,
        max_s=args.max_seconds,
        size=_size(args.size),
        every=args.every,
    )
    print(
        f"wrote {args.out}: {res['frames']} frames of {res['size'][0]}x{res['size'][1]}, "
        f"final error {res['error_mm']:+.2f} mm"
    )
    return 0
