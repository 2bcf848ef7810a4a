"""Gymnasium environments of pour_gym."""

from pour_gym.envs.pour_env import PourEnv

__all__ = ["PourEnv"]
