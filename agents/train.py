"""``pour-gym train``: PPO (stable-baselines3) on Pour-v0, with the hyperparameters of
``configs/ppo.yml`` (rl-baselines3-zoo's format, the one source for both).

The run folder gets ``model.zip`` (and ``vecnormalize.pkl`` when the config normalises),
``config.yml`` (the hyperparameters and arguments used), ``command.txt``, ``progress.csv`` (per
evaluation: timesteps, wall time, mean abs height error mm, spill ml, success rate on the held-out
tasks), ``learning_curve.png``, ``checkpoints/`` and ``best_model.zip`` (with its statistics:
the checkpoint of the lowest held-out error within one pour of the highest held-out success,
:func:`best_checkpoint`). ``--resume`` continues from the latest checkpoint.

The periodic evaluation runs the deterministic policy on :data:`EVAL_TASKS` (``--eval-tasks N``:
those and more drawn from the env's distribution, :func:`heldout_tasks`): volumes and targets
between the paper's grid values (so neither the grid nor the P-controller's tuning pours), over
all cups, both bottles and all liquids, empty and pre-filled cups.
"""

from __future__ import annotations

import copy
import csv
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ALGOS = ("ppo",)
CONFIG_KEYS = ("policy", "n_timesteps", "n_envs")
ZOO_KEYS = ("n_envs", "n_timesteps", "normalize", "env_kwargs", "policy", "env_wrapper")
ENV_ID = "Pour-v0"
#: Beside a residual policy's zip: the kwargs of its :class:`agents.residual.ResidualAction`.
RESIDUAL_FILE = "residual.json"
#: Held-out evaluation tasks: (liquid, bottle, cup, initial volume ml, target mm, pre-fill mm,
#: seed). Volumes and targets lie between the paper's grid values, and none is a tuning pour.
EVAL_TASKS = (
    ("water", "small_opening", "blue", 325.0, 35.0, 0.0, 9001),
    ("milk", "small_opening", "text", 275.0, 45.0, 0.0, 9002),
    ("olive_oil", "wide_opening", "patterned", 425.0, 25.0, 0.0, 9003),
    ("orange_juice", "small_opening", "patterned", 475.0, 55.0, 0.0, 9004),
    ("carbonated_water", "wide_opening", "blue", 475.0, 65.0, 0.0, 9005),
    ("milk", "wide_opening", "blue", 225.0, 25.0, 0.0, 9006),
    ("water", "small_opening", "text", 425.0, 55.0, 0.0, 9007),
    ("milk", "small_opening", "patterned", 375.0, 35.0, 0.0, 9008),
    ("water", "wide_opening", "patterned", 375.0, 45.0, 0.0, 9009),
    ("olive_oil", "small_opening", "text", 325.0, 55.0, 0.0, 9010),
    ("carbonated_water", "small_opening", "patterned", 475.0, 35.0, 15.5, 9011),
    ("milk", "wide_opening", "text", 375.0, 45.0, 22.5, 9012),
    ("orange_juice", "wide_opening", "blue", 425.0, 65.0, 0.0, 9013),
    ("water", "small_opening", "blue", 475.0, 55.0, 27.5, 9014),
    ("milk", "small_opening", "blue", 325.0, 25.0, 12.5, 9015),
    ("olive_oil", "wide_opening", "blue", 275.0, 35.0, 0.0, 9016),
    # Low targets with transparent liquids in empty cups, where the camera first sees the
    # liquid centimetres deep, and more of the rest.
    ("water", "small_opening", "text", 375.0, 25.0, 0.0, 9017),
    ("carbonated_water", "small_opening", "blue", 475.0, 25.0, 0.0, 9018),
    ("water", "wide_opening", "blue", 275.0, 25.0, 0.0, 9019),
    ("olive_oil", "small_opening", "text", 425.0, 25.0, 0.0, 9020),
    ("water", "small_opening", "patterned", 325.0, 25.0, 0.0, 9021),
    ("carbonated_water", "wide_opening", "text", 425.0, 35.0, 0.0, 9022),
    ("water", "small_opening", "blue", 425.0, 35.0, 0.0, 9023),
    ("orange_juice", "small_opening", "text", 325.0, 25.0, 0.0, 9024),
    ("milk", "small_opening", "blue", 475.0, 65.0, 0.0, 9025),
    ("water", "wide_opening", "text", 475.0, 45.0, 17.5, 9026),
    ("olive_oil", "small_opening", "blue", 375.0, 45.0, 0.0, 9027),
    ("carbonated_water", "small_opening", "patterned", 425.0, 55.0, 0.0, 9028),
    ("orange_juice", "wide_opening", "patterned", 375.0, 35.0, 12.5, 9029),
    ("water", "small_opening", "blue", 475.0, 65.0, 0.0, 9030),
    ("milk", "wide_opening", "patterned", 425.0, 55.0, 0.0, 9031),
    ("olive_oil", "wide_opening", "text", 475.0, 65.0, 22.5, 9032),
)


def heldout_tasks(n: int = len(EVAL_TASKS)) -> tuple:
    """``n`` held-out tasks: :data:`EVAL_TASKS` first, then tasks drawn (a fixed seed) from the
    env's distribution, off the grid: liquid, bottle and cup uniform, the cup empty or (half
    of them) pre-filled 10-30 mm, volumes of 200-500 ml in 5 ml steps (never one of the paper's
    values) and targets of 20-70 mm in 0.5 mm steps (never one of the paper's values), none a
    tuning pour (:data:`pour_gym.task.TUNING_POURS`), under the paper's rules. More tasks make
    the choice of the best checkpoint less a matter of a few hard pours (each task is one
    deterministic pour).

    Raises:
        ValueError: if ``n`` is not in [1, 1000].
    """
    from pour_gym.task import PAPER_TARGETS_MM, PAPER_VOLUMES_ML, TUNING_POURS, Task
    from pour_gym.world.catalog import BOTTLES, CUPS, LIQUIDS

    if not 1 <= int(n) <= 1000:
        raise ValueError(f"--eval-tasks must be in [1, 1000], got {n}")
    tasks = list(EVAL_TASKS[: int(n)])
    seen = {t[:6] for t in tasks}
    rng = np.random.default_rng(9100)
    while len(tasks) < int(n):
        liquid, bottle, cup = (str(rng.choice(sorted(c))) for c in (LIQUIDS, BOTTLES, CUPS))
        pre = round(float(rng.uniform(10.0, 30.0)) * 2) / 2 if rng.random() < 0.5 else 0.0
        vol = float(5 * rng.integers(40, 101))
        tgt = round(float(rng.uniform(20.0, 70.0)) * 2) / 2
        task = (liquid, bottle, cup, vol, tgt, pre)
        if vol in PAPER_VOLUMES_ML or tgt in PAPER_TARGETS_MM or task in seen:
            continue
        if task[:5] in TUNING_POURS:
            continue
        try:
            Task(*task).validate()
        except ValueError:
            continue
        seen.add(task)
        tasks.append((*task, 9100 + len(tasks)))
    return tuple(tasks)


PROGRESS_COLUMNS = (
    "timesteps",
    "wall_s",
    "eval_mean_abs_error_mm",
    "eval_spill_ml",
    "eval_success_rate",
)


def load_config(path: str | Path) -> dict:
    """The ``Pour-v0`` entry of an rl-zoo3 hyperparameter file.

    Raises:
        FileNotFoundError: if the file does not exist.
        ValueError: if it has no ``Pour-v0`` entry or lacks a required key.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config {path} not found")
    data = yaml.safe_load(path.read_text()) or {}
    if ENV_ID not in data:
        raise ValueError(f"config {path}: no {ENV_ID!r} entry (keys: {', '.join(data) or 'none'})")
    cfg = dict(data[ENV_ID])
    missing = [k for k in CONFIG_KEYS if k not in cfg]
    if missing:
        raise ValueError(
            f"config {path}: {ENV_ID} lacks {', '.join(missing)} "
            f"(required: {', '.join(CONFIG_KEYS)})"
        )
    return cfg


def _parse(value):
    """rl-zoo3 writes ``policy_kwargs`` and ``normalize`` as Python expressions in strings."""
    if isinstance(value, str) and value.startswith("dict("):
        return eval(value, {"dict": dict, "__builtins__": {}})  # the config is the user's own
    return value


def ppo_kwargs(cfg: dict) -> dict:
    """PPO's own keyword arguments from a config entry (the zoo's keys removed)."""
    kw = {k: _parse(v) for k, v in cfg.items() if k not in ZOO_KEYS}
    return kw


def policy_of(cfg: dict):
    """The config's ``policy``: an SB3 alias (``MlpPolicy``) or, as rl-zoo3 reads it, a
    dotted class path (``agents.asymmetric.AsymmetricPolicy``: the critic alone sees the
    privileged entries of a residual env with ``privileged: true``).

    Raises:
        ValueError: on a dotted path that does not name a class.
    """
    name = cfg["policy"]
    if "." not in name:
        return name
    import importlib

    module, _, attr = name.rpartition(".")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError):
        raise ValueError(f"policy {name!r}: no such class") from None


def make_env(
    liquid_model: str,
    n_envs: int,
    seed: int,
    env_kwargs: dict | None = None,
    residual: dict | None = None,
):
    """The vector env: subprocesses for several workers, in-process for one (deterministic);
    each env wrapped in :class:`agents.residual.ResidualAction` when ``residual`` (its kwargs)
    is given."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    kwargs = {**(env_kwargs or {}), "liquid_model": liquid_model}
    cls = SubprocVecEnv if n_envs > 1 else DummyVecEnv
    return make_vec_env(
        f"pour_gym:{ENV_ID}",
        n_envs=n_envs,
        seed=seed,
        vec_env_cls=cls,
        env_kwargs=kwargs,
        wrapper_class=None if residual is None else _residual_wrapper,
        wrapper_kwargs=residual,
    )


def _load_policy(model, start) -> None:
    """``start``'s policy weights into ``model``'s, where the config's action has more entries
    than ``start``'s (a residual policy given a target offset): the shared entries keep
    ``start``'s output layer and noise, the new ones the fresh near-zero initialisation, so the
    policy starts by acting exactly as ``start`` did. The optimiser starts afresh.

    Raises:
        ValueError: on any other difference of shape (network sizes, fewer actions).
    """
    old_n = start.action_space.shape[0]
    new_n = model.action_space.shape[0]
    if old_n == new_n and start.observation_space.shape == model.observation_space.shape:
        model.set_parameters(start.get_parameters(), exact_match=True, device="cpu")
        return
    mine = model.policy.state_dict()
    theirs = start.policy.state_dict()
    grown = {"action_net.weight": 0, "action_net.bias": 0, "log_std": -1}
    inputs = ("mlp_extractor.policy_net.0.weight", "mlp_extractor.value_net.0.weight")
    for key, value in theirs.items():
        target = mine.get(key)
        if key in inputs and target is not None and target.shape[1] > value.shape[1]:
            # An asymmetric critic's extra inputs: zero weights, so both start as ``start``.
            mine[key] = target.new_zeros(target.shape)
            mine[key][:, : value.shape[1]] = value
            continue
        if target is None or (target.shape != value.shape and key not in grown):
            raise ValueError(f"--init: parameter {key} of shape {tuple(value.shape)} does not fit")
        if target.shape == value.shape:
            mine[key] = value.clone()
        elif new_n > old_n:
            axis = grown[key] % value.ndim
            index = [slice(None)] * value.ndim
            index[axis] = slice(0, old_n)
            mine[key][tuple(index)] = value
        else:
            raise ValueError(f"--init: {old_n} actions cannot start a policy of {new_n}")
    model.policy.load_state_dict(mine)


def _residual_wrapper(env, **kwargs):
    from agents.residual import ResidualAction

    return ResidualAction(env, **kwargs)


def evaluate_policy_on_tasks(
    model,
    vecnorm,
    liquid_model: str,
    env_kwargs: dict | None = None,
    tasks=EVAL_TASKS,
    residual: dict | None = None,
) -> dict:
    """Deterministic episodes on fixed tasks: mean abs height error (mm), spill (ml), success.

    ``residual``: the kwargs of :class:`agents.residual.ResidualAction` the model acts in.
    """
    import gymnasium as gym

    import pour_gym  # noqa: F401

    errs, spills, succ = [], [], []
    kwargs = {**(env_kwargs or {}), "liquid_model": liquid_model}
    env = gym.make(ENV_ID, **kwargs)
    if residual is not None:
        env = _residual_wrapper(env, **residual)
    for liquid, bottle, cup, vol, tgt, pre, seed in tasks:
        obs, info = env.reset(
            seed=seed,
            options={
                "liquid": liquid,
                "bottle": bottle,
                "cup": cup,
                "initial_volume_ml": vol,
                "target_height_mm": tgt,
                "initial_cup_height_mm": pre,
            },
        )
        done, state = False, None
        while not done:
            o = vecnorm.normalize_obs(obs) if vecnorm is not None else obs
            # The state is what a recurrent policy (or the P-controller's latch) carries.
            action, state = model.predict(o, state=state, deterministic=True)
            obs, _, term, trunc, info = env.step(action)
            done = term or trunc
        errs.append(abs(info["true_height_mm"] - tgt))
        spills.append(info["spilled_ml"])
        succ.append(float(info["is_success"]))
    env.close()
    return {
        "eval_mean_abs_error_mm": float(np.mean(errs)),
        "eval_spill_ml": float(np.mean(spills)),
        "eval_success_rate": float(np.mean(succ)),
    }


def _callback(
    out: Path,
    total: int,
    eval_freq: int,
    liquid_model: str,
    env_kwargs: dict,
    t_offset: float,
    eval_tasks,
    residual: dict | None = None,
):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class Progress(BaseCallback):
        """Progress bar (running success and error), periodic evaluation and checkpoints."""

        def _on_training_start(self) -> None:
            self.t0 = time.perf_counter() - t_offset
            # PPO collects whole rollouts: the run ends at the next multiple of one.
            chunk = self.model.n_steps * self.training_env.num_envs
            end = -(-total // chunk) * chunk
            self.bar = tqdm(total=end, initial=self.num_timesteps, unit="step", desc="train")
            self.recent: list[tuple[float, float]] = []
            self.last_eval = self.num_timesteps

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done:
                    err = abs(info["true_height_mm"] - info["target_height_mm"])
                    self.recent = [*self.recent[-49:], (float(info["is_success"]), err)]
            if self.recent:
                s, e = np.mean(self.recent, axis=0)
                self.bar.set_postfix(success=f"{s:.0%}", abs_err_mm=f"{e:.1f}", refresh=False)
            if self.num_timesteps - self.last_eval >= eval_freq:
                self.last_eval = self.num_timesteps
                self.evaluate()
            return True

        def evaluate(self) -> None:
            vecnorm = self.model.get_vec_normalize_env()
            res = evaluate_policy_on_tasks(
                self.model, vecnorm, liquid_model, env_kwargs, eval_tasks, residual
            )
            row = {
                "timesteps": self.num_timesteps,
                "wall_s": round(time.perf_counter() - self.t0, 1),
                **res,
            }
            write_progress(out, row)
            save_checkpoint(self.model, out, self.num_timesteps, row["wall_s"])
            plot_learning_curve(out)
            self.bar.write(
                f"eval @ {self.num_timesteps}: abs err "
                f"{res['eval_mean_abs_error_mm']:.2f} mm, spill "
                f"{res['eval_spill_ml']:.2f} ml, success "
                f"{res['eval_success_rate']:.0%}"
            )

        def _on_training_end(self) -> None:
            self.bar.close()

    return Progress()


def _actor_parameters(policy):
    """The parameters of the action distribution of an SB3 actor-critic policy."""
    params = [*policy.action_net.parameters(), policy.log_std]
    if not policy.share_features_extractor:
        params += list(policy.pi_features_extractor.parameters())
    params += list(policy.mlp_extractor.policy_net.parameters())
    return params


def _CriticWarmup(until: int):
    """A callback that freezes the policy's action distribution until ``until`` timesteps.

    Frozen parameters get no gradient, so Adam leaves them as they are while the value
    function fits the returns; the policy (and its exploration noise) is released at the
    first rollout that ends past ``until``.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class CriticWarmup(BaseCallback):
        def _set(self, trainable: bool) -> None:
            for p in _actor_parameters(self.model.policy):
                p.requires_grad_(trainable)

        def _on_training_start(self) -> None:
            self._set(self.num_timesteps >= until)

        def _on_rollout_end(self) -> None:
            if self.num_timesteps >= until:
                self._set(True)

        def _on_step(self) -> bool:
            return True

    return CriticWarmup()


def write_progress(out: Path, row: dict) -> None:
    """Append one evaluation row to ``progress.csv`` (header first)."""
    path = out / "progress.csv"
    fresh = not path.exists()
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=PROGRESS_COLUMNS)
        if fresh:
            w.writeheader()
        w.writerow(row)


def best_checkpoint(out: Path) -> int | None:
    """Timesteps of the run's best evaluated checkpoint: the lowest held-out mean abs error
    among the checkpoints whose held-out success rate is within one pour of the highest
    (None before the first evaluation).

    One pour of slack: with many held-out tasks a single failed pour moves the success rate
    less than the error separates the checkpoints, and ranking by success first then picks a
    less accurate policy for one pour (the run's ``config.yml`` gives the number of tasks;
    without it no slack).
    """
    path = Path(out) / "progress.csv"
    if not path.exists():
        return None
    with open(path, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if int(r["timesteps"]) > 0]
    if not rows:
        return None
    slack = 0.0
    used = Path(out) / "config.yml"
    if used.is_file():
        n_tasks = len(yaml.safe_load(used.read_text()).get("eval_tasks") or [])
        slack = 1.0 / n_tasks if n_tasks else 0.0
    top = max(float(r["eval_success_rate"]) for r in rows)
    near = [r for r in rows if float(r["eval_success_rate"]) >= top - slack - 1e-9]
    best = min(
        near,
        key=lambda r: (float(r["eval_mean_abs_error_mm"]), -float(r["eval_success_rate"])),
    )
    return int(best["timesteps"])


def save_checkpoint(model, out: Path, timesteps: int, wall_s: float) -> None:
    ck = out / "checkpoints"
    ck.mkdir(exist_ok=True)
    model.save(ck / f"model_{timesteps}.zip")
    vecnorm = model.get_vec_normalize_env()
    if vecnorm is not None:
        vecnorm.save(str(ck / f"model_{timesteps}.vecnormalize.pkl"))
    (ck / "latest.json").write_text(json.dumps({"timesteps": timesteps, "wall_s": wall_s}))


def plot_learning_curve(out: Path) -> None:
    """``learning_curve.png`` from ``progress.csv``: eval error and success over timesteps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(out / "progress.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    t = [int(r["timesteps"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(t, [float(r["eval_mean_abs_error_mm"]) for r in rows], "o-", color="C0")
    ax.set_xlabel("timesteps")
    ax.set_ylabel("held-out mean abs error [mm]", color="C0")
    ax2 = ax.twinx()
    ax2.plot(t, [100 * float(r["eval_success_rate"]) for r in rows], "s--", color="C1")
    ax2.set_ylabel("success [%]", color="C1")
    ax2.set_ylim(-5, 105)
    ax.set_title("PPO on Pour-v0: deterministic policy on the held-out tasks")
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=110)
    plt.close(fig)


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
):
    """Train (or resume) a policy; returns the model. See the module docstring for the outputs.

    Args:
        config: rl-zoo3 hyperparameter file with a ``Pour-v0`` entry.
        out: Run folder.
        timesteps: Total timesteps (default: the config's ``n_timesteps``).
        workers: Environments in parallel, one process each (default: the config's ``n_envs``,
            at most the cores).
        seed: Seed of the environments and the policy.
        liquid_model: ``flow`` or ``particles`` (default: the config's ``env_kwargs``).
        resume: Continue the run in ``out`` from its latest checkpoint.
        algo: Only ``ppo``.
        tensorboard: Also log to ``out/tensorboard``.
        eval_freq: Timesteps between evaluations (default: a tenth of the run, >= 2048).
        eval_tasks: The held-out tasks (:func:`heldout_tasks`); a resumed run keeps its own.
        pretrain: Agent spec of a teacher to clone before PPO starts (see
            :mod:`agents.pretrain`), or None.
        pretrain_episodes: Teacher episodes to clone (default :data:`agents.pretrain.EPISODES`).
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

    Raises:
        ValueError: on an unknown algorithm, a bad config, or bad numbers.
        FileExistsError: if ``out`` holds a run and ``resume`` is not set.
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from pour_gym.world.world import LIQUID_MODELS

    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; valid: {', '.join(ALGOS)}")
    cfg = load_config(config)
    env_kwargs = dict(cfg.get("env_kwargs") or {})
    liquid_model = liquid_model or env_kwargs.pop("liquid_model", "flow")
    env_kwargs.pop("liquid_model", None)
    if liquid_model not in LIQUID_MODELS:
        raise ValueError(
            f"unknown liquid model {liquid_model!r}; valid: {', '.join(LIQUID_MODELS)}"
        )
    total = int(timesteps if timesteps is not None else float(cfg["n_timesteps"]))
    n_envs = int(workers if workers is not None else min(int(cfg["n_envs"]), os.cpu_count() or 1))
    if total < 1 or n_envs < 1:
        raise ValueError(f"--timesteps and --workers must be >= 1, got {total} and {n_envs}")
    out = Path(out)
    latest = out / "checkpoints" / "latest.json"
    if resume and not latest.exists():
        raise FileNotFoundError(f"--resume: no checkpoint in {out / 'checkpoints'}")
    if not resume and out.exists() and any(out.iterdir()):
        raise FileExistsError(
            f"{out} holds another run: pass --resume to continue it, or choose another --out"
        )
    # A resumed run keeps what it was started with (config.yml): its own held-out tasks, so
    # that its curve and its best checkpoint stay on one set whatever this call passes, and
    # whether its observation statistics are kept.
    saved = {}
    if resume and (out / "config.yml").is_file():
        saved = yaml.safe_load((out / "config.yml").read_text()) or {}
        if saved.get("eval_tasks"):
            eval_tasks = tuple(tuple(t) for t in saved["eval_tasks"])
    if init is not None and (pretrain or resume):
        raise ValueError("--init starts a new run from a policy: not with --pretrain or --resume")
    start = start_actions = None
    if init is not None:
        from agents.loader import load_sb3
        from agents.residual import ResidualAgent, action_names

        # A bad path fails before anything is written; a policy trained with the asymmetric
        # critic starts the run whole (its critic and privileged inputs included).
        start = load_sb3(init, whole=True)
        if isinstance(start, ResidualAgent):
            start_actions = action_names(start.scale, start.target_offset_mm)
            start = start.policy
    teacher = None
    if pretrain and not resume:
        from agents.loader import load_agent

        teacher = load_agent(pretrain)  # bad specs fail before anything is written
    if keep_obs_stats and init is None and not resume:
        raise ValueError("--keep-obs-stats keeps the statistics of an --init policy: pass --init")
    if int(critic_warmup) < 0:
        raise ValueError(f"--critic-warmup must be >= 0, got {critic_warmup}")
    n_demo = int(pretrain_episodes) if pretrain_episodes is not None else None
    if n_demo is not None and n_demo < 1:
        raise ValueError(f"--pretrain-episodes must be >= 1, got {pretrain_episodes}")
    from agents.residual import wrapper_spec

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
    out.mkdir(parents=True, exist_ok=True)
    normalize = _parse(cfg.get("normalize", False))
    eval_freq = eval_freq or max(2048, total // 10)
    venv = make_env(liquid_model, n_envs, seed, env_kwargs, residual)
    t_offset = 0.0
    if resume:
        state = json.loads(latest.read_text())
        ck = out / "checkpoints" / f"model_{state['timesteps']}"
        if normalize:
            venv = VecNormalize.load(str(ck) + ".vecnormalize.pkl", venv)
            venv.training = not saved.get("args", {}).get("keep_obs_stats", False)
        model = PPO.load(str(ck) + ".zip", env=venv, device="cpu")
        t_offset = float(state["wall_s"])
    else:
        raw_venv = venv
        if normalize:
            venv = VecNormalize(venv, **(normalize if isinstance(normalize, dict) else {}))
        model = PPO(
            policy_of(cfg),
            venv,
            seed=seed,
            device="cpu",
            verbose=0,
            tensorboard_log=str(out / "tensorboard") if tensorboard else None,
            **ppo_kwargs(cfg),
        )
        used = {
            "algo": algo,
            "env_id": ENV_ID,
            "hyperparams": cfg,
            "config_file": str(config),
            "args": {
                "timesteps": total,
                "workers": n_envs,
                "seed": seed,
                "liquid_model": liquid_model,
                "eval_freq": eval_freq,
                "critic_warmup": int(critic_warmup),
                "keep_obs_stats": bool(keep_obs_stats),
            },
            "eval_tasks": [list(t) for t in eval_tasks],
        }
        if start is not None:
            # A plain policy's observation may be an asymmetric critic's first entries: the
            # new ones start with zero weights (the critic learns to use them).
            n_start = start.model.observation_space.shape[0]
            grows = getattr(model.policy, "actor_inputs", None) == n_start
            if not grows and start.model.observation_space.shape != model.observation_space.shape:
                raise ValueError(
                    f"--init {init}: observations of shape {start.model.observation_space.shape}, "
                    f"the config's env gives {model.observation_space.shape} (a residual policy "
                    "needs the config's env_wrapper, a plain one a config without it)"
                )
            _load_policy(model, start.model)
            if normalize and start.vecnormalize is not None:
                rms = start.vecnormalize.obs_rms
                n_new = model.observation_space.shape[0] - len(rms.mean)
                if n_new > 0:  # the privileged entries: already O(1), start at mean 0, var 1
                    rms = copy.deepcopy(rms)
                    rms.mean = np.concatenate([rms.mean, np.zeros(n_new)])
                    rms.var = np.concatenate([rms.var, np.ones(n_new)])
                venv.obs_rms = rms
                venv.training = not keep_obs_stats
            used["init"] = str(init)
            res = evaluate_policy_on_tasks(
                model, model.get_vec_normalize_env(), liquid_model, env_kwargs, eval_tasks, residual
            )
            write_progress(out, {"timesteps": 0, "wall_s": 0.0, **res})
            print(
                f"starting from {init}: held-out abs err {res['eval_mean_abs_error_mm']:.2f} mm,"
                f" success {res['eval_success_rate']:.0%}",
                flush=True,
            )
        if teacher is not None:
            from agents import pretrain as bc

            t0 = time.perf_counter()
            fit = bc.pretrain(
                model, teacher, raw_venv, venv if normalize else None, n_demo or bc.EPISODES
            )
            used["pretrain"] = {
                "teacher": pretrain,
                "epochs": bc.EPOCHS,
                "dagger_rounds": bc.DAGGER_ROUNDS,
                "log_std": bc.LOG_STD,
                **{k: round(v, 5) if isinstance(v, float) else v for k, v in fit.items()},
            }
            t_offset = time.perf_counter() - t0
            res = evaluate_policy_on_tasks(
                model,
                model.get_vec_normalize_env(),
                liquid_model,
                env_kwargs,
                eval_tasks,
            )
            write_progress(out, {"timesteps": 0, "wall_s": round(t_offset, 1), **res})
            print(
                f"pretrained on {fit['episodes']} episodes labelled by {pretrain} "
                f"({fit['steps']} steps; teacher {fit['teacher_mean_abs_error_mm']:.2f} mm): "
                f"held-out abs err {res['eval_mean_abs_error_mm']:.2f} mm, success "
                f"{res['eval_success_rate']:.0%}",
                flush=True,
            )
        if residual is not None and start is None:
            # The untrained residual policy is its baseline: the curve starts there.
            res = evaluate_policy_on_tasks(
                model, model.get_vec_normalize_env(), liquid_model, env_kwargs, eval_tasks, residual
            )
            write_progress(out, {"timesteps": 0, "wall_s": 0.0, **res})
        (out / "config.yml").write_text(yaml.safe_dump(used, sort_keys=False))
    if residual is not None:
        # What the loader needs to replay the policy on its baseline (agents.loader.load_sb3).
        (out / "checkpoints").mkdir(exist_ok=True)
        for folder in (out, out / "checkpoints"):
            (folder / RESIDUAL_FILE).write_text(json.dumps(residual, sort_keys=True) + "\n")
    command = " ".join(["pour-gym", *sys.argv[1:]]) if sys.argv[1:] else "pour-gym train"
    with open(out / "command.txt", "a") as fh:
        fh.write(command + "\n")
    cb = _callback(out, total, eval_freq, liquid_model, env_kwargs, t_offset, eval_tasks, residual)
    callbacks = [cb] if critic_warmup <= 0 else [_CriticWarmup(int(critic_warmup)), cb]
    remaining = total - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(remaining, callback=callbacks, reset_num_timesteps=False)
            if cb.last_eval != model.num_timesteps:
                cb.evaluate()  # the final policy's row (and checkpoint)
    finally:
        venv.close()
    model.save(out / "model.zip")
    if model.get_vec_normalize_env() is not None:
        model.get_vec_normalize_env().save(str(out / "vecnormalize.pkl"))
    best = best_checkpoint(out)
    if best is not None:
        ck = out / "checkpoints" / f"model_{best}"
        shutil.copyfile(str(ck) + ".zip", out / "best_model.zip")
        if Path(str(ck) + ".vecnormalize.pkl").exists():
            shutil.copyfile(str(ck) + ".vecnormalize.pkl", out / "best_model.vecnormalize.pkl")
        (out / "best_model.txt").write_text(
            f"checkpoint {best}: lowest held-out mean abs error within one pour of the highest "
            "held-out success\n"
        )
    return model
