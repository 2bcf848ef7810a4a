"""``pour-gym benchmark``: standard algorithms from scratch on Pour-v1, several seeds each."""

from __future__ import annotations

import argparse
import os


def add_parser(sub) -> None:
    b = sub.add_parser(
        "benchmark",
        help="train standard algorithms from scratch over several seeds and compare them",
        description="Train each algorithm (configs/benchmark/ALGO.yml: a plain policy on the "
        "wrist, from scratch) over several seeds at one budget, score each run's final policy "
        "on held-out tasks beside the paper's and the best controller, and write "
        "OUT/benchmark.md (mean and spread over seeds of error, success, spill, pour time, "
        "wall time) and OUT/learning_curves.png. --resume finishes an interrupted benchmark.",
    )
    b.add_argument(
        "--algos",
        default="all",
        help="comma-separated: ppo, sac, td3, tqc, recurrent_ppo (the last two need "
        "sb3-contrib), or all",
    )
    b.add_argument("--seeds", type=int, default=3, help="seeds per algorithm (default 3)")
    b.add_argument(
        "--timesteps", type=int, default=50_000, help="env steps per run (default 50000)"
    )
    b.add_argument(
        "--eval-tasks", type=int, default=16, metavar="N", help="held-out tasks (default 16)"
    )
    b.add_argument(
        "--liquid-model", default="flow", choices=["flow", "particles"], help="default flow"
    )
    b.add_argument(
        "--configs", default="configs/benchmark", help="folder of the ALGO.yml rl-zoo3 files"
    )
    b.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="runs in parallel (one core each)"
    )
    b.add_argument("--out", default="runs/benchmark", help="output folder")
    b.add_argument("--resume", action="store_true", help="finish an interrupted benchmark")
    b.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.benchmark import benchmark, parse_algos

    path = benchmark(
        args.out,
        parse_algos(args.algos),
        seeds=args.seeds,
        timesteps=args.timesteps,
        eval_tasks=args.eval_tasks,
        liquid_model=args.liquid_model,
        configs=args.configs,
        workers=args.workers,
        resume=args.resume,
    )
    print(f"wrote {path}")
    return 0
