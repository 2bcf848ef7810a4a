"""Distillation of the privileged teacher into an end-to-end policy with memory (DAgger).

``pour-gym distill --out runs/distill`` trains the policy that ships as ``--agent dagger`` (and
that PPO's updates start ``--agent ppo`` from, ``configs/ppo_dagger_ft.yml``): a
stable-baselines3 PPO ``MlpPolicy`` on the last ``frames`` observations (:mod:`agents.memory`),
acting on the wrist velocity, with no controller inside it. Its teacher,
:class:`agents.teacher.PrivilegedTeacher`, sees the simulation's true state; the student sees
only what the robot sees. Round 0 fits the student (mean squared error of its mean action, its
value to the episodes' returns, the observation statistics from the data:
:func:`agents.training.pretrain.clone`) to the teacher's own episodes, acted with a little noise
so that they cover the states near its path; each further round lets the student act (with
less noise), has the teacher label every state it visits, and refits on everything gathered
(DAgger, Ross et al. 2011). The student learns what the teacher would do from what it can
see: where the camera is late or blind (a shallow transparent liquid, the stream in flight) it
learns the teacher's choice on average over the states that look alike.

After every round the deterministic student is scored on the held-out tasks
(:func:`agents.training.tasks.heldout_tasks`); the folder gets ``progress.csv`` (one row per
round: ``timesteps`` counts the labelled steps so far), ``learning_curve.png``,
``checkpoints/`` (each round's model and statistics, and the data for ``--resume``),
``best_model.zip`` (the round of the lowest held-out error within one pour of the highest
held-out success, :func:`agents.training.folder.best_checkpoint`), ``config.yml`` and
``command.txt``. Training tasks are the env's own draws, which never hold a grid pair.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from agents.training.config import ENV_ID

#: Policy network of the student (the shipped policy's).
NET_ARCH = (128, 128)


@dataclass(frozen=True)
class DistillConfig:
    """A distillation run's settings.

    Attributes:
        frames: Observations the student takes (one per control period: 20 = the last 2 s).
        rounds: DAgger rounds after the teacher's own episodes.
        episodes: The teacher's own episodes (round 0).
        dagger_episodes: Episodes the student acts in per further round.
        noise: Std of the Gaussian noise added to the teacher's actions in round 0, fraction
            of max wrist speed.
        dagger_noise: The same for the student's actions in the further rounds.
        epochs: Passes over all the data per fit.
        anneal: Each fit's learning rate falls to 0 over its epochs (cosine).
        eval_tasks: Held-out tasks scored after each round.
        seed: Seed of the training episodes (episode i is reset with ``seed + i``) and of the
            network's initialisation.
        liquid_model: ``flow`` (fast) or ``particles``.
        env_kwargs: Extra Pour-v1 kwargs of the training and evaluation envs (the training
            env draws the pre-fill: empty or 10-30 mm half the time).
        teacher: :class:`agents.teacher.PrivilegedTeacher` fields that differ from its
            defaults.
    """

    frames: int = 20
    rounds: int = 8
    episodes: int = 150
    dagger_episodes: int = 100
    noise: float = 0.1
    dagger_noise: float = 0.05
    epochs: int = 30
    anneal: bool = True
    eval_tasks: int = 32
    seed: int = 0
    liquid_model: str = "flow"
    env_kwargs: dict = field(default_factory=dict)
    teacher: dict = field(default_factory=dict)

    def validate(self) -> None:
        """Raises:
        ValueError: on a value out of range, naming the valid ones."""
        for name in ("frames", "episodes", "dagger_episodes", "epochs", "eval_tasks"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if int(self.rounds) < 0:
            raise ValueError(f"rounds must be >= 0, got {self.rounds}")
        if self.liquid_model not in ("flow", "particles"):
            raise ValueError(f"liquid_model must be flow or particles, got {self.liquid_model!r}")
        for name in ("noise", "dagger_noise"):
            if not 0.0 <= float(getattr(self, name)) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        from dataclasses import fields

        from agents.teacher import PrivilegedTeacher

        valid = [f.name for f in fields(PrivilegedTeacher)]
        bad = sorted(set(self.teacher) - set(valid))
        if bad:
            raise ValueError(f"unknown teacher setting {bad[0]!r}; valid: {', '.join(valid)}")


def _student_model(cfg: DistillConfig):
    """A fresh PPO model on the stacked observation, and its (not updating) VecNormalize."""
    import gymnasium as gym
    from gymnasium.wrappers import FlattenObservation, FrameStackObservation
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import pour_gym  # noqa: F401

    def make():
        env = gym.make(ENV_ID, liquid_model=cfg.liquid_model, **cfg.env_kwargs)
        return FlattenObservation(FrameStackObservation(env, cfg.frames))

    venv = VecNormalize(DummyVecEnv([make]), norm_obs=True, norm_reward=False)
    venv.training = False
    model = PPO(
        "MlpPolicy",
        venv,
        seed=cfg.seed,
        device="cpu",
        verbose=0,
        gamma=1.0,
        policy_kwargs={"net_arch": list(NET_ARCH), "log_std_init": -3.0},
    )
    return model, venv


class _Episodes:
    """Episodes in one in-process env, the teacher labelling every step."""

    def __init__(self, cfg: DistillConfig) -> None:
        import gymnasium as gym

        import pour_gym  # noqa: F401

        kwargs = {"initial_cup_height_mm": None, **cfg.env_kwargs}
        self.env = gym.make(ENV_ID, liquid_model=cfg.liquid_model, **kwargs)
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)

    def run(self, seed: int, student=None, noise: float = 0.0) -> dict:
        """One episode: the student acts if given (else the teacher), ``noise`` added."""
        from agents.memory import ObsHistory
        from agents.teacher import PrivilegedTeacher

        teacher = PrivilegedTeacher(**self.cfg.teacher)
        obs, info = self.env.reset(seed=seed)
        world = self.env.unwrapped.world
        teacher.reset(world.cup, world.control_dt)
        hist = ObsHistory(self.cfg.frames)
        x = hist.reset(obs)
        xs, labels, rewards, done = [], [], [], False
        while not done:
            label = teacher.act(info)
            xs.append(x)
            labels.append(label)
            a = label if student is None else float(student(x))
            if noise:
                a += noise * float(self.rng.normal())
            obs, r, term, trunc, info = self.env.step(np.array([np.clip(a, -1, 1)], np.float32))
            rewards.append(float(r))
            done = term or trunc
            x = hist.push(obs)
        return {
            "obs": np.asarray(xs, np.float32),
            "actions": np.asarray(labels, np.float32).reshape(-1, 1),
            "returns": np.cumsum(rewards[::-1])[::-1].astype(np.float32),  # gamma 1
        }


def _student(model, vecnorm):
    """The model's deterministic action for one stacked observation (raw)."""
    from agents.loader import SB3Agent

    agent = SB3Agent(model, vecnorm)
    return lambda x: float(agent.predict(x)[0].reshape(-1)[0])


def _gather(episodes: _Episodes, n: int, first_seed: int, student, noise: float, desc: str):
    from tqdm import tqdm

    parts = [
        episodes.run(first_seed + i, student, noise)
        for i in tqdm(range(n), desc=desc, unit="episode", leave=False)
    ]
    return {k: np.concatenate([p[k] for p in parts]) for k in ("obs", "actions", "returns")}


def evaluate(model, vecnorm, cfg: DistillConfig, tasks) -> dict:
    """The deterministic student on ``tasks`` (:func:`agents.training.evaluate_policy_on_tasks`
    with the history kept per episode)."""
    from agents.loader import SB3Agent
    from agents.memory import HistoryAgent
    from agents.training.tasks import evaluate_policy_on_tasks

    agent = HistoryAgent(SB3Agent(model, vecnorm), cfg.frames)
    return evaluate_policy_on_tasks(agent, None, cfg.liquid_model, cfg.env_kwargs, tasks)


def saved_config(out: str | Path) -> DistillConfig:
    """The settings of the distillation in ``out`` (its ``config.yml``).

    Raises:
        FileNotFoundError: if ``out`` holds no started distillation; ValueError: if it holds
            another command's run.
    """
    import yaml

    out = Path(out)
    if not (out / "checkpoints" / "latest.json").is_file() or not (out / "config.yml").is_file():
        raise FileNotFoundError(f"--resume: no distillation in {out}")
    saved = yaml.safe_load((out / "config.yml").read_text()) or {}
    if "distill" not in saved:
        raise ValueError(
            f"--resume: {out} holds another command's run (its config.yml has no distill "
            "settings), not a distillation"
        )
    return DistillConfig(**saved["distill"])


def distill(cfg: DistillConfig, out: str | Path, resume: bool = False) -> dict:
    """Run (or, with ``resume``, continue) a distillation into ``out``; returns the best
    round's held-out scores.

    A resumed run keeps the settings it was started with (:func:`saved_config`): ``cfg`` may
    differ from them in ``rounds`` alone (more rounds continue it; as many or fewer only
    rescore its best round).

    Raises:
        ValueError: on a bad setting, or on resume a setting other than ``rounds`` that
            differs from the run's; FileExistsError: if ``out`` holds a run and not
            ``resume``; FileNotFoundError: if ``resume`` finds no run.
    """
    import shutil

    import yaml

    from agents.loader import load_model
    from agents.training.folder import (
        append_command,
        best_checkpoint,
        plot_learning_curve,
        write_progress,
    )
    from agents.training.pretrain import clone
    from agents.training.tasks import heldout_tasks

    cfg.validate()
    out = Path(out)
    ck = out / "checkpoints"
    state_file = ck / "latest.json"
    if resume:
        saved = saved_config(out)
        changed = [k for k, v in asdict(saved).items() if k != "rounds" and asdict(cfg)[k] != v]
        if changed:
            raise ValueError(
                f"--resume: {out} was run with "
                + ", ".join(f"{k}={getattr(saved, k)!r}" for k in changed)
                + f" (asked: {', '.join(f'{k}={getattr(cfg, k)!r}' for k in changed)}); "
                "a resumed run keeps its settings, only --rounds may change"
            )
    elif (out / "progress.csv").exists():
        raise FileExistsError(f"{out} holds a run: pass --resume or another --out")
    tasks = heldout_tasks(cfg.eval_tasks)
    ck.mkdir(parents=True, exist_ok=True)
    used = {"algo": "ppo (DAgger)", "distill": asdict(cfg), "env_id": ENV_ID}
    used["eval_tasks"] = [list(t) for t in tasks]
    (out / "config.yml").write_text(yaml.safe_dump(used, sort_keys=False))
    append_command(out)

    model, vecnorm = _student_model(cfg)
    episodes = _Episodes(cfg)
    done_rounds, wall0, data = -1, 0.0, None
    if resume:
        state = json.loads(state_file.read_text())
        done_rounds, wall0 = int(state["round"]), float(state["wall_s"])
        saved, saved_norm, _ = load_model(ck / f"model_{state['timesteps']}.zip")
        model.set_parameters(saved.get_parameters(), device="cpu")
        vecnorm.obs_rms = saved_norm.obs_rms
        with np.load(ck / "data.npz") as z:
            data = {k: z[k] for k in ("obs", "actions", "returns")}
    t0 = time.perf_counter() - wall0
    for r in range(done_rounds + 1, cfg.rounds + 1):
        if r == 0:
            data = _gather(episodes, cfg.episodes, cfg.seed, None, cfg.noise, "teacher")
        else:
            first = cfg.seed + cfg.episodes + (r - 1) * cfg.dagger_episodes
            more = _gather(
                episodes,
                cfg.dagger_episodes,
                first,
                _student(model, vecnorm),
                cfg.dagger_noise,
                f"DAgger round {r}",
            )
            data = {k: np.concatenate([data[k], more[k]]) for k in data}
        fit = clone(model, data, vecnorm, epochs=cfg.epochs, anneal=cfg.anneal)
        res = evaluate(model, vecnorm, cfg, tasks)
        wall = time.perf_counter() - t0
        steps = len(data["obs"])
        model.num_timesteps = steps  # the checkpoint's name, as best_model.txt gives it
        model.save(ck / f"model_{steps}.zip")
        vecnorm.save(str(ck / f"model_{steps}.vecnormalize.pkl"))
        np.savez(ck / "data.npz", **data)
        write_progress(out, {"timesteps": steps, "wall_s": round(wall, 1), **res})
        state_file.write_text(json.dumps({"round": r, "timesteps": steps, "wall_s": wall}))
        print(
            f"round {r}: {len(data['obs'])} labelled steps, action mse {fit['action_mse']:.4f}, "
            f"held-out {res['eval_mean_abs_error_mm']:.2f} mm, "
            f"success {100 * res['eval_success_rate']:.0f} %, "
            f"pour {res['eval_pour_time_s']:.1f} s [{wall / 60:.1f} min]",
            flush=True,
        )
    model.save(out / "model.zip")
    vecnorm.save(str(out / "vecnormalize.pkl"))
    best = best_checkpoint(out)
    shutil.copyfile(ck / f"model_{best}.zip", out / "best_model.zip")
    shutil.copyfile(ck / f"model_{best}.vecnormalize.pkl", out / "best_model.vecnormalize.pkl")
    (out / "best_model.txt").write_text(
        f"checkpoint {best}: lowest held-out mean abs error within one pour of the highest "
        "held-out success\n"
    )
    plot_learning_curve(out)
    best_model, best_norm, _ = load_model(out / "best_model.zip")
    return evaluate(best_model, best_norm, cfg, tasks)
