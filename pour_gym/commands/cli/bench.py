"""``pour-gym bench``: steps/s and the split of a step."""

from __future__ import annotations

import argparse

PARTS = ("physics", "threads", "sensing", "env", "randomize", "reset", "replay", "vec", "train")


def add_parser(sub) -> None:
    b = sub.add_parser(
        "bench",
        help="measure the speed of the simulation",
        description="Steps/s and the split of a step. threads: the particle liquid's solver on 1 "
        "and 2 threads (POUR_GYM_THREADS), each in its own process. replay: two particle pours "
        "of one fill, "
        "the second replaying the first's shared steps; randomize: the flow env with "
        "randomize=True against the nominal one; vec: a 2-process vector env against a "
        "1-process one, two independent envs, and what lockstep allows those two envs' steps; "
        "train: PPO's rollouts on the particle liquid with one local worker and on a local Ray "
        "with 1 and 2 actors, and (--liquid-model flow, or the whole bench) PPO's and SAC's "
        "training speed on the flow liquid with their configs, updates included.",
    )
    b.add_argument("--part", choices=["all", *PARTS], default="all")
    b.add_argument("--episodes", type=int, default=5, help="env episodes to time")
    b.add_argument("--volume", type=float, default=400.0, help="initial volume, ml")
    b.add_argument(
        "--against",
        metavar="REV",
        help="compare with commit REV: the physics (particles), env (flow) and sensing "
        "(the particle env's whole step while pouring) parts run in a "
        "worktree of REV and in this tree, alternating, each with its own numba cache; prints "
        "each figure's speed ratio and its spread over the rounds",
    )
    b.add_argument("--rounds", type=int, default=3, help="timed rounds per tree (--against)")
    b.add_argument(
        "--liquid-model",
        default="flow",
        choices=["particles", "flow"],
        help="liquid model of a single part (the whole bench runs both)",
    )
    b.add_argument(
        "--out",
        metavar="FILE",
        help="also write the run's record (command, version, commit, machine, date, results) "
        "as JSON; docs/speed.md's figures are written from those in docs/bench/",
    )
    b.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.against is not None:
        from pour_gym.commands import bench_against

        probes = list(bench_against.PROBES) if args.part == "all" else [args.part]
        res = bench_against.compare(args.against, probes, rounds=args.rounds, progress=print)
        print(bench_against.table(res, args.against))
        _save(args, "against", res)
        return 0
    from pour_gym.commands import bench

    parts = list(PARTS) if args.part == "all" else [args.part]
    # The whole bench measures both liquid models; one part, the model asked for.
    models = ["flow", "particles"] if args.part == "all" else [args.liquid_model]
    res: dict = {}
    if "physics" in parts:
        for m in models:
            r = res[f"physics_{m}"] = bench.bench_physics(volume_ml=args.volume, liquid_model=m)
            bench.print_physics(r)
    if "threads" in parts:
        r = res["threads"] = bench.bench_threads()
        bench.print_threads(r)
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
            if m == "flow":  # the state rung without the camera: the physics alone
                kw = {"obs_mode": "state", "camera": False}
                r = bench.bench_env(episodes=args.episodes, liquid_model=m, env_kwargs=kw)
                res["env_flow_state"] = r
                bench.print_env(r)
    if "randomize" in parts:
        r = res["randomize"] = bench.bench_randomize()
        bench.print_randomize(r)
    if "reset" in parts:
        for m in models:
            r = res[f"reset_{m}"] = bench.bench_reset(20 if m == "flow" else 6, liquid_model=m)
            bench.print_reset(r)
    if "replay" in parts:
        bench.print_replay(bench.bench_replay())
    if "vec" in parts:
        r = res["vec"] = bench.bench_vec(liquid_model="flow")
        bench.print_vec(r)
    if "train" in parts:
        # The particle liquid's rollouts on Ray (what a cluster is for), and the learners'
        # training speed on the flow liquid (what training from scratch runs on).
        if args.part == "all" or args.liquid_model == "particles":
            r = res["train"] = bench.bench_train(liquid_model="particles")
            bench.print_train(r)
        if args.part == "all" or args.liquid_model == "flow":
            r = res["learners"] = bench.bench_learners(liquid_model="flow")
            bench.print_learners(r)
    bench.print_targets(res)
    _save(args, "bench", res)
    return 0


def _save(args: argparse.Namespace, kind: str, res: dict) -> None:
    if args.out:
        from pour_gym.commands import bench_record

        rec = bench_record.record(kind, res, getattr(args, "argv", None))
        path = bench_record.write(args.out, rec)
        print(f"wrote {path}")
