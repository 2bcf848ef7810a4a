"""``pour-gym distill``: the end-to-end policy, distilled from the privileged teacher (DAgger)."""

from __future__ import annotations

import argparse

#: The options that set a field of ``agents.training.distill.DistillConfig`` (unset: its
#: default; the module is imported only when the command runs, so that ``pour-gym --help``
#: stays light).
_FIELDS = ("frames", "rounds", "episodes", "dagger_episodes", "epochs", "eval_tasks", "seed")


def add_parser(sub) -> None:
    d = sub.add_parser(
        "distill",
        help="train an end-to-end policy with memory from the privileged teacher (DAgger)",
        description="Distil agents.teacher.PrivilegedTeacher (a rate cascade on the "
        "simulation's true state) into a PPO MlpPolicy on the last FRAMES observations, "
        "acting on the wrist with no controller inside (agents/training/distill.py): the teacher's "
        "episodes, then DAgger rounds in which the student acts and the teacher labels. "
        "Writes OUT/best_model.zip (the round chosen on the held-out tasks), progress.csv, "
        "learning_curve.png, config.yml, command.txt; --resume continues an interrupted run. "
        "Unset options take agents.training.distill.DistillConfig's defaults (20 frames, "
        "8 rounds).",
    )
    d.add_argument("--frames", type=int, help="observations the policy takes")
    d.add_argument("--rounds", type=int, help="DAgger rounds after the teacher's episodes")
    d.add_argument("--episodes", type=int, help="teacher episodes")
    d.add_argument("--dagger-episodes", type=int, help="student episodes per round")
    d.add_argument("--epochs", type=int, help="passes over the data per fit")
    d.add_argument("--eval-tasks", type=int, metavar="N", help="held-out tasks")
    d.add_argument(
        "--no-anneal",
        dest="anneal",
        action="store_false",
        help="keep each fit's learning rate constant (default: cosine to 0)",
    )
    d.add_argument("--seed", type=int, help="seed of the episodes and the network")
    d.add_argument(
        "--liquid-model", choices=["flow", "particles"], help="the liquid (default: flow)"
    )
    d.add_argument(
        "--teacher",
        metavar="KEY=VALUE,...",
        help="agents.teacher.PrivilegedTeacher settings other than its defaults",
    )
    d.add_argument(
        "--randomize",
        action="store_true",
        default=None,
        help="train and score under randomised physics (Pour-v1's randomize=True)",
    )
    d.add_argument("--out", default="runs/distill", help="output folder")
    d.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run with its own settings (only --rounds may change)",
    )
    # Unset options are None, so that a resumed run is told apart from one asking for other
    # settings.
    d.set_defaults(func=run, anneal=None)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from agents.training.distill import DistillConfig, distill, saved_config

    given = {k: getattr(args, k) for k in _FIELDS if getattr(args, k) is not None}
    for key in ("anneal", "liquid_model"):
        if getattr(args, key) is not None:
            given[key] = getattr(args, key)
    if args.randomize is not None:
        given["env_kwargs"] = {"randomize": True}
    if args.teacher is not None:
        from dataclasses import fields

        from agents.p_controller import parse_options
        from agents.teacher import PrivilegedTeacher

        valid = [f.name for f in fields(PrivilegedTeacher)]
        given["teacher"] = parse_options(args.teacher, valid, "teacher")
    base = saved_config(args.out) if args.resume else DistillConfig()
    cfg = replace(base, **given)
    res = distill(cfg, args.out, resume=args.resume)
    print(
        f"best round on {cfg.eval_tasks} held-out tasks: {res['eval_mean_abs_error_mm']:.2f} mm, "
        f"success {100 * res['eval_success_rate']:.0f} %, pour {res['eval_pour_time_s']:.1f} s "
        f"-> {args.out}/best_model.zip"
    )
    return 0
