"""A training run's spec: every argument of ``pour-gym train`` checked, and what follows from
them and the config, before anything is written."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import yaml

from agents.training.config import algo_class, check_hyperparameters, load_config, parse_value
from agents.training.folder import latest_checkpoint
from agents.training.shaping import devices_of
from agents.training.tasks import EVAL_TASKS

#: Where a run's env workers can run.
BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class RunSpec:
    """What a run does (see :func:`agents.training.train` for the arguments)."""

    config: str | Path
    """The hyperparameter file, as given."""
    cfg: dict
    """Its ``Pour-v1`` entry."""
    out: Path
    """The run folder."""
    total: int
    """Total timesteps."""
    n_envs: int
    """Envs stepped together (the vector env's width)."""
    workers: int
    """Processes they run in: one per env, or all in this process (1)."""
    devices: list
    """The training devices of the config's ``env_wrapper`` (:mod:`agents.training.shaping`)."""
    seed: int
    liquid_model: str
    env_kwargs: dict
    """The config's ``env_kwargs`` without the liquid model."""
    resume: bool
    algo: str
    tensorboard: bool
    eval_freq: int
    """Timesteps between evaluations."""
    eval_tasks: tuple
    """The held-out tasks (a resumed run's own)."""
    saved: dict
    """A resumed run's ``config.yml`` (empty for a new run)."""
    init: str | Path | None
    start: object | None
    """The ``--init`` policy (an :class:`agents.loader.SB3Agent`), or None."""
    pretrain: str | None
    teacher: object | None
    """The agent cloned before PPO starts, or None."""
    pretrain_episodes: int | None
    critic_warmup: int
    keep_obs_stats: bool
    residual: dict | None
    """The kwargs of the config's :class:`agents.residual.ResidualAction`, or None."""
    normalize: bool | dict
    """The config's ``normalize`` (VecNormalize's kwargs when a dict)."""
    backend: str = "local"
    """Where the env workers run: ``local`` (processes) or ``ray`` (Ray actors)."""
    address: str | None = None
    """The Ray cluster joined (``ray`` only; None: a local Ray)."""


def _resumed(out: Path, resume: bool, eval_tasks) -> tuple[dict, tuple]:
    """A resumed run keeps what it was started with (config.yml): its own held-out tasks, so
    that its curve and its best checkpoint stay on one set whatever this call passes, and
    whether its observation statistics are kept."""
    if resume:
        latest_checkpoint(out)  # raises FileNotFoundError without one
    if not resume and out.exists() and any(out.iterdir()):
        raise FileExistsError(
            f"{out} holds another run: pass --resume to continue it, or choose another --out"
        )
    saved = {}
    if resume and (out / "config.yml").is_file():
        saved = yaml.safe_load((out / "config.yml").read_text()) or {}
        if saved.get("eval_tasks"):
            eval_tasks = tuple(tuple(t) for t in saved["eval_tasks"])
    return saved, eval_tasks


def _start(init, pretrain, resume) -> tuple[object | None, tuple | None, object | None]:
    """The ``--init`` policy, its residual actions, and the ``--pretrain`` teacher."""
    if init is not None and (pretrain or resume):
        raise ValueError("--init starts a new run from a policy: not with --pretrain or --resume")
    start = start_actions = None
    if init is not None:
        from agents.loader import load_sb3
        from agents.memory import HistoryAgent
        from agents.residual import ResidualAgent, action_names

        # A bad path fails before anything is written; a policy trained with the asymmetric
        # critic starts the run whole (its critic and privileged inputs included).
        start = load_sb3(init, whole=True)
        if isinstance(start, HistoryAgent):  # its frames come from the config's FrameHistory
            start = start.agent
        if isinstance(start, ResidualAgent):
            start_actions = action_names(start.scale, start.target_offset_mm)
            start = start.policy
    teacher = None
    if pretrain and not resume:
        from agents.loader import load_agent

        teacher = load_agent(pretrain)  # bad specs fail before anything is written
    return start, start_actions, teacher


def _residual(cfg: dict, init, teacher, start_actions) -> dict | None:
    """The config's residual wrapper, checked against the run's start."""
    from agents.residual import action_names, wrapper_spec

    wrapped = wrapper_spec(cfg)
    residual = None if wrapped is None else wrapped[1]
    if residual is not None and teacher is not None:
        raise ValueError(
            "--pretrain clones a teacher into a plain policy: not with a residual env_wrapper"
        )
    if start_actions is not None and residual is not None:
        mine = action_names(residual.get("scale", 0.3), residual.get("target_offset_mm", 0.0))
        if mine[: len(start_actions)] != start_actions:
            raise ValueError(
                f"--init {init}: its actions ({', '.join(start_actions)}) are not the first of "
                f"the config's ({', '.join(mine)})"
            )
    if residual is not None:
        from agents.p_controller import controller

        controller(residual.get("base", "p-controller-rate"))  # a bad base fails here
    return residual


def env_layout(n_envs: int, workers: int | None = None) -> tuple[int, int]:
    """The envs and the processes they run in: ``(envs, workers)``.

    The config's ``n_envs`` envs run one per process when the cores allow it, else all in
    this process (SB3's ``DummyVecEnv``: the policy batched over them, the way one core trains
    fastest). ``--workers N`` asks for N processes: with fewer than the envs, the envs in N
    equal groups, one a process (:class:`~agents.training.grouped_vec_env.GroupedSubprocVecEnv`:
    every core stepping envs, the policy batched over all of them here); N envs if the config
    has fewer; 1 for every env in this process.

    Raises:
        ValueError: on fewer than 1.
    """
    if n_envs < 1 or (workers is not None and int(workers) < 1):
        raise ValueError(f"n_envs and --workers must be >= 1, got {n_envs} and {workers}")
    if workers is None:
        return n_envs, (n_envs if n_envs <= (os.cpu_count() or 1) else 1)
    workers = int(workers)
    return max(n_envs, workers), workers


def run_spec(
    config,
    out,
    timesteps=None,
    workers=None,
    seed=0,
    liquid_model=None,
    resume=False,
    algo="ppo",
    tensorboard=False,
    eval_freq=None,
    eval_tasks=EVAL_TASKS,
    pretrain=None,
    pretrain_episodes=None,
    init=None,
    critic_warmup=0,
    keep_obs_stats=False,
    backend="local",
    address=None,
) -> RunSpec:
    """Check :func:`agents.training.train`'s arguments and resolve them into a spec.

    Raises:
        ValueError: on an unknown algorithm, a bad config, or bad numbers.
        FileExistsError: if ``out`` holds a run and ``resume`` is not set.
        FileNotFoundError: on a missing config, ``--init`` policy or checkpoint to resume.
    """
    from pour_gym.sim.world import LIQUID_MODELS

    algo_class(algo)  # unknown, or its package missing: one line

    ppo_only = [n for n, v in (("--init", init), ("--pretrain", pretrain)) if v]
    ppo_only += ["--critic-warmup"] if int(critic_warmup) > 0 else []
    if algo != "ppo" and ppo_only:
        raise ValueError(f"{', '.join(ppo_only)}: for --algo ppo only, not {algo}")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if address and backend != "ray":
        raise ValueError("--address is for --backend ray")
    cfg = load_config(config)
    env_kwargs = dict(cfg.get("env_kwargs") or {})
    liquid_model = liquid_model or env_kwargs.pop("liquid_model", "flow")
    env_kwargs.pop("liquid_model", None)
    if liquid_model not in LIQUID_MODELS:
        raise ValueError(
            f"unknown liquid model {liquid_model!r}; valid: {', '.join(LIQUID_MODELS)}"
        )
    total = int(timesteps if timesteps is not None else float(cfg["n_timesteps"]))
    n_envs, workers = env_layout(int(cfg["n_envs"]), workers)
    if total < 1:
        raise ValueError(f"--timesteps must be >= 1, got {total}")
    out = Path(out)
    saved, eval_tasks = _resumed(out, resume, eval_tasks)
    if saved.get("algo", algo) != algo:
        raise ValueError(f"--resume: {out} was trained with --algo {saved['algo']}, not {algo}")
    start, start_actions, teacher = _start(init, pretrain, resume)
    if keep_obs_stats and init is None and not resume:
        raise ValueError("--keep-obs-stats keeps the statistics of an --init policy: pass --init")
    if eval_freq is not None and int(eval_freq) < 1:
        raise ValueError(f"--eval-freq must be >= 1, got {eval_freq}")
    check_hyperparameters(algo, cfg, config)
    if int(critic_warmup) < 0:
        raise ValueError(f"--critic-warmup must be >= 0, got {critic_warmup}")
    n_demo = int(pretrain_episodes) if pretrain_episodes is not None else None
    if n_demo is not None and n_demo < 1:
        raise ValueError(f"--pretrain-episodes must be >= 1, got {pretrain_episodes}")
    return RunSpec(
        config=config,
        cfg=cfg,
        out=out,
        total=total,
        n_envs=n_envs,
        workers=workers,
        devices=devices_of(cfg),
        seed=seed,
        liquid_model=liquid_model,
        env_kwargs=env_kwargs,
        resume=resume,
        algo=algo,
        tensorboard=tensorboard,
        eval_freq=eval_freq or max(2048, total // 10),
        eval_tasks=eval_tasks,
        saved=saved,
        init=init,
        start=start,
        pretrain=pretrain,
        teacher=teacher,
        pretrain_episodes=n_demo,
        critic_warmup=int(critic_warmup),
        keep_obs_stats=keep_obs_stats,
        residual=_residual(cfg, init, teacher, start_actions),
        normalize=parse_value(cfg.get("normalize", False)),
        backend=backend,
        address=address,
    )
