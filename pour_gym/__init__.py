"""pour_gym: a Gymnasium environment for learning robot pouring from RGB-D perception."""

import os

import gymnasium as gym

from pour_gym.containers import BOTTLES, CUPS, get_bottle, get_cup
from pour_gym.geometry import Container
from pour_gym.liquids import LIQUIDS, Liquid, get_liquid

__version__ = "0.1.0"

# One numba thread per process; scale with vector environments.
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

gym.register(
    id="Pour-v0",
    entry_point="pour_gym.envs.pour_env:PourEnv",
    max_episode_steps=600,
)

__all__ = [
    "BOTTLES",
    "CUPS",
    "LIQUIDS",
    "Container",
    "Liquid",
    "get_bottle",
    "get_cup",
    "get_liquid",
]
