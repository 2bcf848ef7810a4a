"""``train()``: a run from its spec to its folder."""

from __future__ import annotations

from pathlib import Path

import yaml

from agents.training.callbacks import critic_warmup as warmup_callback
from agents.training.callbacks import progress_callback
from agents.training.config import ENV_ID, OFF_POLICY, algo_class, algo_kwargs, policy_of
from agents.training.folder import (
    append_command,
    latest_checkpoint,
    save_final,
    write_residual,
)
from agents.training.spec import RunSpec, run_spec
from agents.training.start import from_clone, from_policy, write_row_zero
from agents.training.tasks import EVAL_TASKS, make_env


def _used(spec: RunSpec) -> dict:
    """The run's ``config.yml``: the hyperparameters and the arguments it was started with."""
    return {
        "algo": spec.algo,
        "env_id": ENV_ID,
        "hyperparams": spec.cfg,
        "config_file": str(spec.config),
        "args": {
            "timesteps": spec.total,
            "n_envs": spec.n_envs,
            "workers": spec.workers,
            "backend": spec.backend,
            "seed": spec.seed,
            "liquid_model": spec.liquid_model,
            "eval_freq": spec.eval_freq,
            "critic_warmup": spec.critic_warmup,
            "keep_obs_stats": bool(spec.keep_obs_stats),
        },
        "eval_tasks": [list(t) for t in spec.eval_tasks],
    }


def _resumed_model(spec: RunSpec, venv):
    """The latest checkpoint's model (with its replay buffer, off-policy) and statistics on
    ``venv``, and its wall time, s."""
    from stable_baselines3.common.vec_env import VecNormalize

    ck, wall_s = latest_checkpoint(spec.out)
    if spec.normalize:
        venv = VecNormalize.load(str(ck) + ".vecnormalize.pkl", venv)
        venv.training = not spec.saved.get("args", {}).get("keep_obs_stats", False)
    model = algo_class(spec.algo).load(str(ck) + ".zip", env=venv, device="cpu")
    buffer = Path(str(ck) + ".replay_buffer.pkl")
    if spec.algo in OFF_POLICY and buffer.is_file():
        model.load_replay_buffer(buffer)
    return model, venv, wall_s


def _new_model(spec: RunSpec, raw_venv):
    """A new model (from the ``--init`` policy or a clone of the teacher, when given), its
    env, and the wall time already spent, s; writes ``config.yml`` and row 0."""
    from stable_baselines3.common.vec_env import VecNormalize

    venv, t_offset = raw_venv, 0.0
    if spec.normalize:
        kw = spec.normalize if isinstance(spec.normalize, dict) else {}
        venv = VecNormalize(raw_venv, **kw)
    model = algo_class(spec.algo)(
        policy_of(spec.cfg),
        venv,
        seed=spec.seed,
        device="cpu",
        verbose=0,
        tensorboard_log=str(spec.out / "tensorboard") if spec.tensorboard else None,
        **algo_kwargs(spec.cfg, venv.action_space.shape[0]),
    )
    used = _used(spec)
    if spec.start is not None:
        from_policy(model, venv, spec, used)
    if spec.teacher is not None:
        t_offset = from_clone(model, raw_venv, venv, spec, used)
    if spec.residual is not None and spec.start is None:
        # The untrained residual policy is its baseline: the curve starts there.
        write_row_zero(model, spec)
    (spec.out / "config.yml").write_text(yaml.safe_dump(used, sort_keys=False))
    return model, venv, t_offset


def train(
    config: str | Path,
    out: str | Path,
    timesteps: int | None = None,
    workers: int | None = None,
    seed: int = 0,
    liquid_model: str | None = None,
    resume: bool = False,
    algo: str = "ppo",
    tensorboard: bool = False,
    eval_freq: int | None = None,
    eval_tasks=EVAL_TASKS,
    pretrain: str | None = None,
    pretrain_episodes: int | None = None,
    init: str | Path | None = None,
    critic_warmup: int = 0,
    keep_obs_stats: bool = False,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
):
    """Train (or resume) a policy; returns the model. See :mod:`agents.training` for the
    outputs.

    Args:
        config: rl-zoo3 hyperparameter file with a ``Pour-v1`` entry.
        out: Run folder.
        timesteps: Total timesteps (default: the config's ``n_timesteps``).
        workers: Processes of the envs (see :func:`agents.training.spec.env_layout`: the
            config's ``n_envs`` envs one per process, in groups of a few processes, or all
            in this one).
        seed: Seed of the environments and the policy.
        liquid_model: ``flow`` or ``particles`` (default: the config's ``env_kwargs``).
        resume: Continue the run in ``out`` from its latest checkpoint.
        algo: One of :data:`~agents.training.config.ALGOS` (``tqc`` and ``recurrent_ppo``
            need sb3-contrib); ``--init``, ``--pretrain`` and ``--critic-warmup`` are PPO's.
        tensorboard: Also log to ``out/tensorboard``.
        eval_freq: Timesteps between evaluations (default: a tenth of the run, >= 2048).
        eval_tasks: The held-out tasks (:func:`~agents.training.tasks.heldout_tasks`); a
            resumed run keeps its own.
        pretrain: Agent spec of a teacher to clone before PPO starts (see
            :mod:`agents.training.pretrain`), or None.
        pretrain_episodes: Teacher episodes to clone (default
            :data:`agents.training.pretrain.EPISODES`).
        init: Start from this stable-baselines3 PPO zip (or run folder; its weights and
            observation statistics, e.g. a shipped policy) instead of a new policy; the
            config's hyperparameters apply from there.
        critic_warmup: Timesteps at the start during which only the value function learns
            (the policy's weights and noise frozen): PPO's first updates otherwise follow the
            advantages of an untrained critic, and move a policy that already pours (a residual
            one, or a pretrained one) away from it.
        keep_obs_stats: With ``init``: the start policy's observation statistics stay fixed
            (the ``VecNormalize`` is not updated): a policy's inputs otherwise move under it
            while it trains (with its weights frozen, the shipped policy's held-out error moved
            from 0.58 to 0.66 mm in the first 30k steps of a run from it).
        backend: ``local`` (env processes) or ``ray`` (one Ray actor per worker, the learner
            here: :class:`agents.training.ray_vec_env.RayVecEnv`); the same seed, the same run.
        address: The Ray cluster to join (``host:port`` or ``auto``; ``ray`` only; default: a
            local Ray with ``workers`` CPUs).
        progress: Show the progress bar (off where several runs share a terminal).

    Raises:
        ValueError: on an unknown algorithm, a bad config, or bad numbers.
        FileExistsError: if ``out`` holds a run and ``resume`` is not set.
    """
    spec = run_spec(
        config, out, timesteps, workers, seed, liquid_model, resume, algo, tensorboard,
        eval_freq, eval_tasks, pretrain, pretrain_episodes, init, critic_warmup, keep_obs_stats,
        backend, address,
    )  # fmt: skip
    spec.out.mkdir(parents=True, exist_ok=True)
    raw_venv = make_env(
        spec.liquid_model,
        spec.n_envs,
        spec.seed,
        spec.env_kwargs,
        spec.residual,
        spec.backend,
        spec.address,
        spec.workers,
        spec.devices,
    )
    if spec.resume:
        model, venv, t_offset = _resumed_model(spec, raw_venv)
    else:
        model, venv, t_offset = _new_model(spec, raw_venv)
    if spec.residual is not None:
        write_residual(spec.out, spec.residual)
    append_command(spec.out)
    cb = progress_callback(
        spec.out,
        spec.total,
        spec.eval_freq,
        spec.liquid_model,
        spec.env_kwargs,
        t_offset,
        spec.eval_tasks,
        spec.residual,
        progress,
        spec.devices,
    )
    callbacks = [cb] if spec.critic_warmup <= 0 else [warmup_callback(spec.critic_warmup), cb]
    remaining = spec.total - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(remaining, callback=callbacks, reset_num_timesteps=False)
            if cb.last_eval != model.num_timesteps:
                cb.evaluate()  # the final policy's row (and checkpoint)
    finally:
        venv.close()
    save_final(model, spec.out)
    return model
