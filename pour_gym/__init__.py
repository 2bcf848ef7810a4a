"""pour_gym: a Gymnasium environment for learning robot pouring from RGB-D perception."""

import os

# The one place the numba thread count is set (before numba is imported anywhere): one thread
# per process by default, scaled with vector environments and worker processes;
# POUR_GYM_THREADS=N gives the particle liquid's solver N threads (PBFConfig.threads).
os.environ.setdefault("NUMBA_NUM_THREADS", os.environ.get("POUR_GYM_THREADS", "1"))

import gymnasium as gym

from pour_gym.numba_cache import install as _lock_numba_cache
from pour_gym.world.catalog import (
    BOTTLES,
    CUPS,
    LIQUIDS,
    Liquid,
    get_bottle,
    get_cup,
    get_liquid,
)
from pour_gym.world.geometry import Container

__version__ = "0.6.0"
#: The env id this version registers (Gymnasium's rule: a change of what it learns bumps it).
ENV_ID = "Pour-v1"

# Before any kernel (pour_gym.liquid, pour_gym.sensing) loads or saves its cache: processes
# compiling at once must not corrupt it.
_lock_numba_cache()

gym.register(
    id=ENV_ID,
    entry_point="pour_gym.env:PourEnv",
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
