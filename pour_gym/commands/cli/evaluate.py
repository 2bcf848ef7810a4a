"""``pour-gym evaluate``: the paper's experiments with an agent."""

from __future__ import annotations

import argparse
import os

#: The agent specs every command that runs an agent accepts.
AGENT_HELP = (
    "p-controller[:key=value,...] (the paper's), p-controller-rate[:...], "
    "p-controller-lead[:...], ppo (the end-to-end policy), ppo-residual, "
    "ppo:PATH or, for a policy of another "
    "algorithm, sac:PATH, td3:PATH, tqc:PATH, recurrent_ppo:PATH"
)


def add_parser(sub) -> None:
    e = sub.add_parser(
        "evaluate",
        help="rerun the paper's experiments with an agent",
        description="Rerun the paper's experiments (290 pours) with an agent. Every finished "
        "pour is appended to OUT/pours.partial.csv, with what made the run beside it; "
        "--resume finishes an interrupted run and refuses one with another agent (or other "
        "policy files under its name), liquid model or grid.",
    )
    e.add_argument("--agent", default="p-controller", help=AGENT_HELP)
    e.add_argument(
        "--experiment", default="all", help="experiment name(s), comma-separated, or all"
    )
    e.add_argument("--pours", type=int, default=None, help="pours per condition (default: grid's)")
    e.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes")
    e.add_argument("--out", default="runs/evaluate", help="output folder")
    e.add_argument(
        "--grid",
        default=None,
        help="experiment grid: paper (the default, configs/experiments.yml), test (the shipped "
        "test grid, configs/test_grid.yml: off-grid values, its own seed, never used for a "
        "choice) or a grid YAML file",
    )
    e.add_argument(
        "--grid-seeds",
        type=int,
        default=1,
        help="draw the grid this many times (its seed, then the next ones) and run every draw: "
        "the paper's findings then take their standard errors over the draws (3 for the "
        "committed findings)",
    )
    e.add_argument(
        "--cup-depth",
        action="append",
        default=None,
        metavar="CUP=MM",
        help="pour into a catalog cup made MM deep inside (repeatable; a sensitivity run, e.g. "
        "text=80); the pours it cannot hold are left out",
    )
    e.add_argument("--resume", action="store_true", help="finish an interrupted run in --out")
    e.add_argument(
        "--liquid-model",
        default="particles",
        choices=["particles", "flow"],
        help="particles (Position Based Fluids) or flow (reduced-order, fast)",
    )
    e.add_argument("--backend", default="local", help="local (process pool) or ray")
    e.add_argument(
        "--address",
        default=None,
        help="Ray cluster to join, host:port or auto (--backend ray; default: a "
        "local Ray with --workers CPUs)",
    )
    e.add_argument(
        "--randomize",
        nargs="?",
        const="default",
        default=None,
        metavar="SET",
        help="draw the physics per pour from its seed (the same draws for every agent): "
        "default (Pour-v1's randomize=True ranges), heldout (the packaged held-out set, wider) "
        "or a YAML file of {name: [low, high]}",
    )
    e.add_argument(
        "--state-rung",
        action="store_true",
        help="let a policy trained on the simulator's true state (obs_mode state) act on it; "
        "refused without this, and recorded in the run's config",
    )
    e.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.evaluate import main as eval_main

    eval_main(
        args.agent,
        args.experiment,
        args.pours,
        args.workers,
        args.out,
        args.grid,
        args.resume,
        args.liquid_model,
        args.backend,
        args.address,
        args.randomize,
        args.state_rung,
        args.grid_seeds,
        _cup_depths(args.cup_depth),
    )
    return 0


def _cup_depths(items: list[str] | None) -> dict[str, float] | None:
    """``--cup-depth CUP=MM`` items as {cup: mm}.

    Raises:
        ValueError: on an item that is not CUP=MM with MM a number.
    """
    if not items:
        return None
    out = {}
    for item in items:
        name, _, mm = item.partition("=")
        try:
            out[name.strip()] = float(mm)
        except ValueError:
            raise ValueError(f"--cup-depth must be CUP=MM (e.g. text=80), got {item!r}") from None
    return out
