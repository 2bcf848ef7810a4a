"""A run's hyperparameters: the ``Pour-v0`` entry of an rl-baselines3-zoo file
(``configs/ppo.yml``), read as ``pour-gym train`` and rl-zoo3 both read it."""

from __future__ import annotations

from pathlib import Path

import yaml

ALGOS = ("ppo",)
CONFIG_KEYS = ("policy", "n_timesteps", "n_envs")
#: rl-zoo3's own keys, not PPO's arguments.
ZOO_KEYS = ("n_envs", "n_timesteps", "normalize", "env_kwargs", "policy", "env_wrapper")
ENV_ID = "Pour-v0"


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


def parse_value(value):
    """rl-zoo3 writes ``policy_kwargs`` and ``normalize`` as Python expressions in strings."""
    if isinstance(value, str) and value.startswith("dict("):
        return eval(value, {"dict": dict, "__builtins__": {}})  # the config is the user's own
    return value


def ppo_kwargs(cfg: dict) -> dict:
    """PPO's own keyword arguments from a config entry (the zoo's keys removed)."""
    return {k: parse_value(v) for k, v in cfg.items() if k not in ZOO_KEYS}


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
