"""A run's hyperparameters: the ``Pour-v1`` entry of an rl-baselines3-zoo file
(``configs/benchmark/ALGO.yml``, ``configs/ppo.yml``, ...), read as ``pour-gym train`` and
rl-zoo3 both read it."""

from __future__ import annotations

from pathlib import Path

import yaml

#: The algorithms ``pour-gym train --algo`` runs, by rl-zoo3's names: (module, class). TQC and
#: RecurrentPPO are sb3-contrib's (the ``contrib`` extra).
ALGO_CLASSES = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "td3": ("stable_baselines3", "TD3"),
    "tqc": ("sb3_contrib", "TQC"),
    "recurrent_ppo": ("sb3_contrib", "RecurrentPPO"),
}
ALGOS = tuple(ALGO_CLASSES)
#: Algorithms that learn from a replay buffer (saved with each checkpoint, so a resumed run
#: keeps its experience).
OFF_POLICY = ("sac", "td3", "tqc")
CONFIG_KEYS = ("policy", "n_timesteps", "n_envs")
#: rl-zoo3's own keys, not the algorithm's arguments (``noise_type`` and ``noise_std`` become
#: its ``action_noise``, as rl-zoo3 builds it).
ZOO_KEYS = (
    "n_envs",
    "n_timesteps",
    "normalize",
    "env_kwargs",
    "policy",
    "env_wrapper",
    "noise_type",
    "noise_std",
)
ENV_ID = "Pour-v1"


def algo_class(algo: str):
    """The stable-baselines3 (or sb3-contrib) class of an algorithm of :data:`ALGOS`.

    Raises:
        ValueError: on an unknown algorithm, naming the valid ones, or one of sb3-contrib's
            where it is not installed.
    """
    import importlib

    if algo not in ALGO_CLASSES:
        raise ValueError(f"unknown algo {algo!r}; valid: {', '.join(ALGOS)}")
    module, name = ALGO_CLASSES[algo]
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError:
        raise ValueError(
            f"--algo {algo} needs {module.replace('_', '-')}: pip install 'pour_gym[contrib]'"
        ) from None


def default_config(algo: str) -> str:
    """The config ``pour-gym train --algo ALGO`` reads without ``--config``: the algorithm's
    benchmark config, on the wrist from scratch (PPO's too: ``configs/ppo.yml`` is the
    residual policy's, ``--agent ppo-residual``)."""
    return f"configs/benchmark/{algo}.yml"


def check_hyperparameters(algo: str, cfg: dict, path: str | Path) -> None:
    """Refuse a config whose hyperparameters the algorithm does not take (another algorithm's
    config), before anything is written.

    Raises:
        ValueError: naming the keys and the algorithm's own config.
    """
    import inspect

    accepted = inspect.signature(algo_class(algo).__init__).parameters
    foreign = [k for k in cfg if k not in ZOO_KEYS and k not in accepted]
    if foreign:
        raise ValueError(
            f"config {path}: {ALGO_CLASSES[algo][1]} takes no {', '.join(foreign)} (another "
            f"algorithm's config?); --algo {algo}'s own: --config {default_config(algo)}"
        )


def load_config(path: str | Path) -> dict:
    """The ``Pour-v1`` entry of an rl-zoo3 hyperparameter file.

    Raises:
        FileNotFoundError: if the file does not exist.
        ValueError: if it has no ``Pour-v1`` entry or lacks a required key.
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


class LinearSchedule:
    """rl-zoo3's ``lin_X``: X times the progress remaining (1 at the start, 0 at the end)."""

    def __init__(self, initial: float) -> None:
        self.initial = float(initial)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial

    def __repr__(self) -> str:
        return f"lin_{self.initial:g}"


def parse_value(value):
    """rl-zoo3 writes ``policy_kwargs`` and ``normalize`` as Python expressions in strings, and
    a linearly decaying learning rate or clip range as ``lin_X`` (:class:`LinearSchedule`).

    Raises:
        ValueError: on a ``lin_`` value that is not a number.
    """
    if isinstance(value, str) and value.startswith("dict("):
        return eval(value, {"dict": dict, "__builtins__": {}})  # the config is the user's own
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            return LinearSchedule(float(value[4:]))
        except ValueError:
            raise ValueError(f"{value!r}: lin_ takes a number, e.g. lin_3e-4") from None
    return value


def algo_kwargs(cfg: dict, n_actions: int = 1) -> dict:
    """The algorithm's own keyword arguments from a config entry: the zoo's keys removed, and
    its ``noise_type: normal`` / ``noise_std`` turned into a Gaussian ``action_noise`` of that
    standard deviation on each of ``n_actions`` entries (rl-zoo3's own reading).

    Raises:
        ValueError: on a ``noise_type`` other than ``normal``.
    """
    kwargs = {k: parse_value(v) for k, v in cfg.items() if k not in ZOO_KEYS}
    noise = cfg.get("noise_type")
    if noise is not None:
        if noise != "normal":
            raise ValueError(f"noise_type {noise!r}; valid: normal")
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise

        std = float(cfg.get("noise_std", 0.1))
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), std * np.ones(n_actions))
    return kwargs


def policy_of(cfg: dict):
    """The config's ``policy``: an SB3 alias (``MlpPolicy``) or, as rl-zoo3 reads it, a
    dotted class path (``agents.training.asymmetric.AsymmetricPolicy``: the critic alone sees the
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
