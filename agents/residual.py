"""Residual policies: a learned correction on top of a baseline controller.

A policy trained from scratch in Pour-v0 first has to learn what the rate cascade already does
(search, pour, stop, rotate back), and cloned from it, it loses the cascade's precision (held-out
error 1.2 mm after cloning against the cascade's 0.3). A residual policy starts *as* the
baseline: the wrist command is ``clip(base + scale * a, -1, 1)``, where ``base`` is the baseline
controller's action for the same observation and ``a`` the policy's output in [-1, 1]. SB3
initialises PPO's action layer near zero, so the untrained policy pours like the baseline and
PPO learns only what to change (e.g. search more slowly where a transparent liquid stays unseen
until it is centimetres deep).

The base matters: the shipped policy corrects the paper's controller, which searches again
whenever the filtered rate falls below 1 mm/s, so no correction can stall its pour. On the rate
cascade, which creeps onto the target, exploration held at -0.015 rad/s stalls pours short of
it until the time limit, and PPO learned to pour faster and less precisely (README, Train).

The policy observes the env's 9 entries plus the baseline's action (the baseline's memory of
its stop, which the observation alone does not carry). It still sees only what the robot knows:
the baseline acts on the same observation.

:class:`ResidualAction` is the training-side wrapper (rl-zoo3's ``env_wrapper`` format, so the
same config trains under ``pour-gym train`` and ``rl_zoo3.train``); :class:`ResidualAgent`
replays a trained residual policy with the ``predict`` of the other agents.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

#: Import path of the wrapper, as configs name it.
WRAPPER = "agents.residual.ResidualAction"


def _augment(obs: np.ndarray, base: np.ndarray) -> np.ndarray:
    return np.concatenate([np.asarray(obs, np.float32).reshape(-1), base.reshape(-1)]).astype(
        np.float32
    )


def _combine(base: np.ndarray, residual, scale: float) -> np.ndarray:
    a = np.clip(np.asarray(residual, np.float32).reshape(-1), -1.0, 1.0)
    return np.clip(base.reshape(-1) + scale * a, -1.0, 1.0).astype(np.float32)


class ResidualAction(gym.Wrapper):
    """Pour-v0 whose action corrects a baseline controller's.

    Observation: the env's ``Box(9)`` followed by the baseline's action (fraction of the
    maximum wrist speed), ``Box(10)``. Action: ``Box(-1, 1, (1,))``; the env receives
    ``clip(base + scale * action, -1, 1)``. The env's ``info`` is passed on unchanged, with
    ``base_action`` added.

    Args:
        env: A Pour-v0 env (vector observation).
        base: Spec of the baseline controller (:func:`agents.p_controller.controller`), e.g.
            ``"p-controller"``.
        scale: Largest correction, fraction of the maximum wrist speed.
        time_weight: Weight of the env's ``reward_time`` term in the reward the policy is
            trained on (1: the env's reward; the other terms always count fully).
    """

    def __init__(
        self,
        env: gym.Env,
        base: str = "p-controller-rate",
        scale: float = 0.3,
        time_weight: float = 1.0,
    ):
        from agents.p_controller import controller

        super().__init__(env)
        if not 0.0 < float(scale) <= 2.0:
            raise ValueError(f"residual scale must be in (0, 2], got {scale}")
        if not 0.0 <= float(time_weight) <= 1.0:
            raise ValueError(f"time_weight must be in [0, 1], got {time_weight}")
        self.base_spec, self.scale, self.time_weight = base, float(scale), float(time_weight)
        self.base = controller(base)
        inner = env.observation_space
        if not isinstance(inner, spaces.Box) or inner.shape is None or len(inner.shape) != 1:
            raise ValueError("ResidualAction needs the vector observation (observe_depth=False)")
        self.observation_space = spaces.Box(
            np.append(inner.low, -1.0).astype(np.float32),
            np.append(inner.high, 1.0).astype(np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._obs = None
        self._state = None
        self._base_action = np.zeros(1, np.float32)

    def _observe(self, obs, start: bool) -> np.ndarray:
        self._obs = obs
        act, self._state = self.base.predict(
            obs, state=self._state, episode_start=np.array([start]), deterministic=True
        )
        self._base_action = np.asarray(act, np.float32).reshape(1)
        return _augment(obs, self._base_action)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._state = None
        return self._observe(obs, True), info

    def step(self, action):
        cmd = _combine(self._base_action, action, self.scale)
        obs, reward, term, trunc, info = self.env.step(cmd)
        reward = float(reward) - (1.0 - self.time_weight) * float(info["reward_time"])
        info = {**info, "base_action": float(self._base_action[0])}
        return self._observe(obs, False), reward, term, trunc, info


class ResidualAgent:
    """A trained residual policy with its baseline, as one agent (``predict`` like SB3's).

    Args:
        policy: The residual policy (an :class:`agents.loader.SB3Agent`, observations of 10).
        base: Spec of the baseline controller it was trained on.
        scale: The correction's scale it was trained with.
    """

    def __init__(self, policy, base: str, scale: float) -> None:
        from agents.p_controller import controller

        self.policy, self.base_spec, self.scale = policy, base, float(scale)
        self.base = controller(base)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """Action(s) for observation(s) of Pour-v0: (9,) -> (1,), (n, 9) -> (n, 1).

        ``state`` is the baseline's (pass back what was returned).
        """
        obs = np.asarray(observation, np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        base, state = self.base.predict(obs, state, episode_start, deterministic=True)
        base = np.asarray(base, np.float32).reshape(len(obs), 1)
        aug = np.concatenate([obs, base], axis=1)
        res, _ = self.policy.predict(aug, deterministic=deterministic)
        res = np.asarray(res, np.float32).reshape(len(obs), 1)
        act = np.clip(base + self.scale * np.clip(res, -1.0, 1.0), -1.0, 1.0)
        return (act[0] if single else act), state


def wrapper_spec(cfg: dict) -> tuple[str, dict] | None:
    """The ``(base, scale)`` kwargs of a config's residual ``env_wrapper``, or None.

    Accepts rl-zoo3's forms: a class path, or a list of ``{class path: kwargs}`` / paths.

    Raises:
        ValueError: on a wrapper other than :data:`WRAPPER` (this project trains no other).
    """
    spec = cfg.get("env_wrapper")
    if spec is None:
        return None
    items = spec if isinstance(spec, list) else [spec]
    found = None
    for item in items:
        name, kwargs = next(iter(item.items())) if isinstance(item, dict) else (item, {})
        if name != WRAPPER:
            raise ValueError(f"env_wrapper {name!r} is not supported; valid: {WRAPPER}")
        found = dict(kwargs or {})
    return None if found is None else (WRAPPER, found)
