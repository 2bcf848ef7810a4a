"""Suite-wide setup: the compiled kernels built once, before pytest-xdist's workers start.

With a fresh numba cache (a new clone, CI), the workers would otherwise compile the same
kernels at once while other processes of the suite (subprocess and vector-env tests) load
them from the cache; such runs have crashed those processes (SIGSEGV) now and then. The
controller process compiles them first, alone, so the workers and their subprocesses only
load them.
"""

from __future__ import annotations


def _warm_kernels() -> None:
    """A short particle pour and a short flow pour through Pour-v1: every kernel the
    default suite's envs run compiled into (or loaded from) numba's cache."""
    import gymnasium as gym
    import numpy as np

    import pour_gym  # noqa: F401

    for liquid_model, steps in (("flow", 40), ("particles", 20)):
        env = gym.make("Pour-v1", liquid_model=liquid_model, liquid="water", cup="blue")
        env.reset(seed=0)
        for k in range(steps):
            env.step(np.array([1.0 if k < steps - 4 else -1.0], np.float32))
        env.close()


def pytest_configure(config) -> None:
    # Only in the process that starts the workers (an xdist worker has ``workerinput``).
    if hasattr(config, "workerinput") or not config.getoption("numprocesses", None):
        return
    _warm_kernels()
