"""The ``pour-gym`` command line."""

from __future__ import annotations

import argparse
import os
import sys


def _bench(args: argparse.Namespace) -> int:
    from pour_gym.commands import bench

    parts = ["physics", "sensing", "env", "reset", "replay", "vec"]
    parts = parts if args.part == "all" else [args.part]
    # The whole bench measures both liquid models; one part, the model asked for.
    models = ["flow", "particles"] if args.part == "all" else [args.liquid_model]
    res: dict = {}
    if "physics" in parts:
        for m in models:
            r = res[f"physics_{m}"] = bench.bench_physics(volume_ml=args.volume, liquid_model=m)
            bench.print_physics(r)
    if "sensing" in parts:
        bench.print_sensing(bench.bench_sensing())
    if "env" in parts:
        for m in models:
            for policy in ("p-controller", "random"):
                if m == "particles" and args.part == "all" and policy == "random":
                    continue  # minutes per episode: the P-controller's say enough
                eps = 1 if m == "particles" and args.part == "all" else args.episodes
                r = bench.bench_env(episodes=eps, liquid_model=m, policy=policy)
                res[f"env_{m}_{policy}"] = r
                bench.print_env(r)
    if "reset" in parts:
        for m in models:
            r = res[f"reset_{m}"] = bench.bench_reset(20 if m == "flow" else 6, liquid_model=m)
            bench.print_reset(r)
    if "replay" in parts:
        bench.print_replay(bench.bench_replay())
    if "vec" in parts:
        r = res["vec"] = bench.bench_vec(liquid_model="flow")
        bench.print_vec(r)
    bench.print_targets(res)
    return 0


def _static(args: argparse.Namespace) -> int:
    from pour_gym.commands.static import print_table, static_error

    liquids = args.liquid or ["water", "milk"]
    results = [static_error(liq, args.height, args.cup, args.frames, args.seed) for liq in liquids]
    print_table(results)
    return 0


def _fit_kalman(args: argparse.Namespace) -> int:
    from pour_gym.commands.fit_kalman import main as fit_main

    fit_main(write=not args.dry_run, out_path=args.out)
    return 0


def _fit_flow(args: argparse.Namespace) -> int:
    from pour_gym.commands.fit_flow import main as fit_main

    fit_main(dry_run=args.dry_run, recordings=args.recordings, out=args.out)
    return 0


def _train(args: argparse.Namespace) -> int:
    from agents.train import heldout_tasks, train

    extra = {} if args.eval_tasks is None else {"eval_tasks": heldout_tasks(args.eval_tasks)}
    train(
        args.config,
        args.out,
        timesteps=args.timesteps,
        workers=args.workers,
        seed=args.seed,
        liquid_model=args.liquid_model,
        resume=args.resume,
        algo=args.algo,
        tensorboard=args.tensorboard,
        pretrain=args.pretrain,
        pretrain_episodes=args.pretrain_episodes,
        init=args.init,
        critic_warmup=args.critic_warmup,
        keep_obs_stats=args.keep_obs_stats,
        **extra,
    )
    print(f"wrote {args.out}/model.zip")
    return 0


def _record(args: argparse.Namespace) -> int:
    from pour_gym.commands.record import record

    task = {
        "liquid": args.liquid,
        "bottle": args.bottle,
        "cup": args.cup,
        "initial_volume_ml": args.volume,
        "target_height_mm": args.target,
        "initial_cup_height_mm": args.prefill,
    }
    try:
        size = tuple(int(x) for x in args.size.lower().split("x"))
        assert len(size) == 2 and min(size) >= 60
    except (ValueError, AssertionError):
        raise ValueError(
            f"--size must be WIDTHxHEIGHT (>= 60 px each), got {args.size!r}"
        ) from None
    res = record(
        args.out,
        agent=args.agent,
        task=task,
        liquid_model=args.liquid_model,
        seed=args.seed,
        fps=args.fps,
        max_s=args.max_seconds,
        size=size,
        every=args.every,
    )
    print(
        f"wrote {args.out}: {res['frames']} frames of {res['size'][0]}x{res['size'][1]}, "
        f"final error {res['error_mm']:+.2f} mm"
    )
    return 0


def _tune(args: argparse.Namespace) -> int:
    from pour_gym.commands.tune import main as tune_main

    if args.calibrate_latency:
        from pour_gym.commands.tune import calibrate_latency

        calibrate_latency(workers=args.workers, out=args.out, liquid_model=args.liquid_model)
        return 0
    tune_main(agent=args.agent, workers=args.workers, out=args.out, liquid_model=args.liquid_model)
    return 0


def _report(args: argparse.Namespace) -> int:
    from pour_gym.commands.evaluate import compare, findings, report

    if args.findings is not None:
        print(findings([args.out, *args.findings]))
    elif args.compare:
        print(compare(args.out, args.compare))
    else:
        print(report(args.out))
    return 0


def _evaluate(args: argparse.Namespace) -> int:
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
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pour-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("bench", help="measure the speed of the simulation")
    b.add_argument(
        "--part",
        choices=["all", "physics", "sensing", "env", "reset", "replay", "vec"],
        default="all",
    )
    b.add_argument("--episodes", type=int, default=5, help="env episodes to time")
    b.add_argument("--volume", type=float, default=400.0, help="initial volume, ml")
    b.add_argument(
        "--liquid-model",
        default="flow",
        choices=["particles", "flow"],
        help="liquid model of a single part (the whole bench runs both)",
    )
    b.set_defaults(func=_bench)
    s = sub.add_parser("static", help="the paper's Table 1: static height error at 60 mm")
    s.add_argument("--liquid", action="append", help="liquid (repeatable; default water, milk)")
    s.add_argument("--height", type=float, default=60.0, help="true liquid height, mm")
    s.add_argument("--cup", default="blue", help="cup: blue, text or patterned")
    s.add_argument("--frames", type=int, default=200)
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=_static)
    k = sub.add_parser("fit-kalman", help="fit the Kalman filter's R and q from simulated pours")
    k.add_argument("--dry-run", action="store_true", help="print, do not write the file")
    k.add_argument("--out", default="kalman.yml", help="where to write the fitted parameters")
    k.set_defaults(func=_fit_kalman)
    f = sub.add_parser(
        "fit-flow", help="fit the reduced-order liquid's constants against the particle liquid"
    )
    f.add_argument("--dry-run", action="store_true", help="print, do not write the file")
    f.add_argument("--out", default="flow.yml", help="where to write the fitted constants")
    f.add_argument(
        "--recordings",
        default="runs/fit_flow/recordings.npz",
        help="particle recordings: loaded if the file exists, else recorded and saved there",
    )
    f.set_defaults(func=_fit_flow)
    e = sub.add_parser("evaluate", help="rerun the paper's experiments with an agent")
    e.add_argument(
        "--agent",
        default="p-controller",
        help="p-controller[:key=value,...] (the paper's), p-controller-rate[:...], "
        "p-controller-lead[:...], ppo (the shipped policy) or ppo:PATH",
    )
    e.add_argument(
        "--experiment", default="all", help="experiment name(s), comma-separated, or all"
    )
    e.add_argument("--pours", type=int, default=None, help="pours per condition (default: grid's)")
    e.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes")
    e.add_argument("--out", default="runs/evaluate", help="output folder")
    e.add_argument(
        "--grid", default=None, help="experiment grid YAML (default: the paper's, as in configs/)"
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
    e.set_defaults(func=_evaluate)
    r = sub.add_parser("report", help="rebuild summary.md and figures from a run's pours.csv")
    r.add_argument("out", help="the --out folder of a finished evaluate run")
    r.add_argument("--compare", metavar="OTHER", help="print a per-condition table beside OTHER")
    r.add_argument(
        "--findings",
        metavar="OTHER",
        nargs="*",
        default=None,
        help="print the paper's findings checked on this run and the OTHER runs, a column each",
    )
    r.set_defaults(func=_report)
    tr = sub.add_parser("train", help="train a PPO policy (stable-baselines3) on Pour-v0")
    tr.add_argument("--algo", default="ppo", help="the algorithm (ppo)")
    tr.add_argument("--config", default="configs/ppo.yml", help="rl-zoo3 hyperparameter file")
    tr.add_argument("--timesteps", type=int, default=None, help="default: the config's")
    tr.add_argument("--workers", type=int, default=None, help="env processes (default: all cores)")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument(
        "--liquid-model",
        default=None,
        choices=["particles", "flow"],
        help="default: the config's env_kwargs (flow)",
    )
    tr.add_argument("--out", default="runs/train", help="run folder")
    tr.add_argument("--resume", action="store_true", help="continue from the latest checkpoint")
    tr.add_argument("--tensorboard", action="store_true", help="also log to OUT/tensorboard")
    tr.add_argument(
        "--pretrain",
        metavar="AGENT",
        default=None,
        help="clone this agent (as for evaluate, e.g. p-controller-rate) before PPO starts",
    )
    tr.add_argument(
        "--pretrain-episodes",
        type=int,
        default=None,
        help="teacher episodes to clone (default 120)",
    )
    tr.add_argument(
        "--init",
        metavar="PATH",
        default=None,
        help="start from this SB3 PPO zip or run folder (e.g. agents/ppo/Pour-v0.zip)",
    )
    tr.add_argument(
        "--eval-tasks",
        type=int,
        default=None,
        metavar="N",
        help="held-out tasks per evaluation: the 32 fixed ones, then drawn off-grid ones "
        "(default 32)",
    )
    tr.add_argument(
        "--critic-warmup",
        type=int,
        default=0,
        metavar="N",
        help="train only the value function for the first N timesteps (default 0)",
    )
    tr.add_argument(
        "--keep-obs-stats",
        action="store_true",
        help="with --init: keep the start policy's observation statistics fixed (not updated "
        "by the run)",
    )
    tr.set_defaults(func=_train)
    rc = sub.add_parser("record", help="one pour as a video: side view, depth crop, heights")
    rc.add_argument("--out", required=True, help="FILE.gif or FILE.mp4")
    rc.add_argument("--agent", default="p-controller", help="as for evaluate")
    rc.add_argument("--liquid", default=None)
    rc.add_argument("--bottle", default=None)
    rc.add_argument("--cup", default=None)
    rc.add_argument("--volume", type=float, default=None, help="initial volume, ml")
    rc.add_argument("--target", type=float, default=None, help="target height, mm")
    rc.add_argument("--prefill", type=float, default=0.0, help="initial cup height, mm")
    rc.add_argument("--liquid-model", default="flow", choices=["particles", "flow"])
    rc.add_argument("--seed", type=int, default=0)
    rc.add_argument("--fps", type=float, default=10.0)
    rc.add_argument("--every", type=int, default=1, help="keep every n-th control step")
    rc.add_argument("--size", default="960x320", help="frame size WIDTHxHEIGHT, px")
    rc.add_argument("--max-seconds", type=float, default=60.0, help="longest recording, s")
    rc.set_defaults(func=_record)
    t = sub.add_parser("tune", help="tune the P-controller's gains off the evaluation grid")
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
    t.set_defaults(func=_tune)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, FileExistsError) as err:
        # Bad input: one clear line, not a traceback.
        parser.exit(2, f"pour-gym {args.command}: error: {err}\n")


if __name__ == "__main__":
    sys.exit(main())
