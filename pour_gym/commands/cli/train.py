"""``pour-gym train``: PPO (stable-baselines3) on Pour-v1."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    tr = sub.add_parser(
        "train",
        help="train a policy (PPO, SAC, TD3, TQC, RecurrentPPO) on Pour-v1",
        description="An algorithm of stable-baselines3 (ppo, sac, td3) or sb3-contrib (tqc, "
        "recurrent_ppo) on Pour-v1 with an rl-zoo3 config (configs/benchmark/ALGO.yml: each on "
        "the wrist from scratch; configs/ppo.yml: the residual policy); with the config's "
        "env_wrapper a "
        "residual policy on a controller (optionally with a target offset and, with "
        "privileged: true and policy: agents.training.asymmetric.AsymmetricPolicy, a critic "
        "that sees the simulation's state); optionally from a clone of an agent or from a policy. "
        "Writes model.zip, vecnormalize.pkl, config.yml, command.txt, progress.csv, "
        "learning_curve.png and best_model.zip into OUT.",
    )
    tr.add_argument(
        "--algo",
        default="ppo",
        help="ppo, sac, td3, tqc or recurrent_ppo (the last two need sb3-contrib)",
    )
    tr.add_argument(
        "--config",
        default=None,
        help="rl-zoo3 hyperparameter file (default: configs/benchmark/ALGO.yml, the algorithm "
        "on the wrist from scratch; configs/ppo.yml is the residual policy's)",
    )
    tr.add_argument("--timesteps", type=int, default=None, help="default: the config's")
    tr.add_argument(
        "--workers",
        type=int,
        default=None,
        help="env processes: one per env of the config's n_envs, fewer (the envs in that many "
        "equal groups, the policy batched over all of them; 2 on 2 cores trains fastest), or 1 "
        "(every env in this process); default one per env when the cores allow, else 1; more "
        "than n_envs: that many envs",
    )
    tr.add_argument("--seed", type=int, default=0, help="seed of the run")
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
        help="start from this SB3 PPO zip or run folder (e.g. agents/ppo_residual/Pour-v1.zip)",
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
        "--eval-freq",
        type=int,
        default=None,
        metavar="N",
        help="timesteps between held-out evaluations (default: a tenth of the run, >= 2048)",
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
    tr.add_argument(
        "--backend",
        default="local",
        help="where the env workers run: local (processes) or ray (one Ray actor each, the "
        "learner in this process)",
    )
    tr.add_argument(
        "--address",
        default=None,
        help="Ray cluster to join, host:port or auto (--backend ray; default: a local Ray "
        "with --workers CPUs)",
    )
    tr.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        metavar="N",
        help="threads of the learner's own math (default 1: the envs are the parallelism, and "
        "two runs at once on 2 cores each want one core; with torch's default of all cores two "
        "such runs trained at ~250 env steps/s each, with 1 at ~1100)",
    )
    tr.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from agents.training import heldout_tasks, train
    from agents.training.config import default_config
    from pour_gym.commands.evaluate.runner import check_backend

    check_backend(args.backend, args.address)  # ray installed, the cluster answering
    if args.torch_threads < 1:
        raise ValueError(f"--torch-threads must be >= 1, got {args.torch_threads}")
    import torch

    torch.set_num_threads(args.torch_threads)
    extra = {} if args.eval_tasks is None else {"eval_tasks": heldout_tasks(args.eval_tasks)}
    train(
        args.config or default_config(args.algo),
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
        eval_freq=args.eval_freq,
        critic_warmup=args.critic_warmup,
        keep_obs_stats=args.keep_obs_stats,
        backend=args.backend,
        address=args.address,
        **extra,
    )
    print(f"wrote {args.out}/model.zip")
    return 0
