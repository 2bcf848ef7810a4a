"""Residual policies: a learned correction on top of a baseline controller.

A policy trained from scratch in Pour-v1 first has to learn what the rate cascade already does
(search, pour, stop, rotate back), and cloned from it, it loses the cascade's precision (held-out
error 1.2 mm after cloning against the cascade's 0.3). A residual policy starts *as* the
baseline: the wrist command is ``clip(base + scale * a, -1, 1)``, where ``base`` is the baseline
controller's action for the same observation and ``a`` the policy's output in [-1, 1]. SB3
initialises PPO's action layer near zero, so the untrained policy pours like the baseline and
PPO learns only what to change (e.g. search more slowly where a transparent liquid stays unseen
until it is centimetres deep).

The base matters for a correction of the wrist: the paper's controller searches again
whenever the filtered rate falls below 1 mm/s, so no correction can stall its pour; on the rate
cascade, which creeps onto the target, exploration held at -0.015 rad/s stalls pours short of
it until the time limit, and PPO learned to pour faster and less precisely (docs/fidelity.md,
Limitations). The residual policy (``--agent ppo-residual``) therefore has no correction
(``scale`` 0): it is the offset alone, on the rate cascade with the paper's slow search
(``p-controller-rate:kh=0.3,kv=0.02,search_speed=0.08``,
``agents/ppo_residual/Pour-v1.residual.json``).

With ``target_offset_mm`` > 0 the policy has an offset action (after the correction, or alone
with ``scale`` 0): it moves the baseline's target
down by up to that many mm (up, for a negative action), so it can make the baseline stop earlier
or later than at the target itself. A stop's delay over-pours by an amount that the
observation predicts (the filtered rate, the liquid's optical class), and an offset of the
setpoint shifts the final height almost one for one, where a velocity correction has to be
timed to the control step; the offset never moves the wrist itself, so it cannot stall a pour.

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


def action_names(scale: float, target_offset_mm: float) -> tuple[str, ...]:
    """The entries of the residual action: ``"correction"`` (when ``scale`` > 0), then
    ``"offset"`` (when ``target_offset_mm`` > 0)."""
    return ("correction",) * (float(scale) > 0.0) + ("offset",) * (float(target_offset_mm) > 0.0)


def _offset_mm(residual, n: int, target_offset_mm: float) -> np.ndarray:
    """(n,) offsets of the baseline's target, mm, that ``n`` residual actions ask for (the
    offset is an action's last entry)."""
    res = np.asarray(residual, np.float32).reshape(n, -1)
    return target_offset_mm * np.clip(res[:, -1], -1.0, 1.0)


def _combine(base: np.ndarray, residual, scale: float) -> np.ndarray:
    if scale == 0.0:
        return np.clip(base.reshape(-1), -1.0, 1.0).astype(np.float32)
    a = np.clip(np.asarray(residual, np.float32).reshape(-1)[:1], -1.0, 1.0)
    return np.clip(base.reshape(-1) + scale * a, -1.0, 1.0).astype(np.float32)


def _offset_obs(obs: np.ndarray, residual, target_offset_mm: float) -> np.ndarray:
    """The observation(s) with the target and the remaining height moved down by the offset the
    residual's last entry asks for (``target_offset_mm`` x that entry, mm); unchanged when
    ``target_offset_mm`` is 0."""
    if target_offset_mm == 0.0:
        return obs
    from pour_gym.env import OBS_INDEX

    n_obs = 1 if np.ndim(obs) == 1 else len(obs)
    delta = _offset_mm(residual, n_obs, target_offset_mm)
    out = np.array(obs, np.float32, copy=True).reshape(n_obs, -1)
    out[:, OBS_INDEX["target_height"]] -= delta
    out[:, OBS_INDEX["remaining_height"]] -= delta
    return out.reshape(np.shape(obs))


class ResidualAction(gym.Wrapper):
    """Pour-v1 whose action corrects a baseline controller's.

    Observation: the env's ``Box(9)`` followed by the baseline's action for it (fraction of the
    maximum wrist speed; with a target offset, the action at the offset of the previous step),
    ``Box(10)`` (with ``privileged``, the simulation's state after them).
    Action: ``Box(-1, 1, (k,))``: the correction (when ``scale`` > 0), then the offset (when
    ``target_offset_mm`` > 0); the env receives ``clip(base + scale * correction, -1, 1)``,
    where ``base`` is the baseline's action for the observation with its target moved down by
    ``target_offset_mm * offset`` (with ``scale`` 0 the policy only moves the baseline's target,
    and the wrist command is the baseline's own). The env's ``info`` is passed on unchanged,
    with ``base_action`` and ``target_offset_mm`` added.

    Args:
        env: A Pour-v1 env (vector observation).
        base: Spec of the baseline controller (:func:`agents.p_controller.controller`), e.g.
            ``"p-controller"``.
        scale: Largest correction, fraction of the maximum wrist speed (0: no correction
            action).
        time_weight: Weight of the env's ``reward_time`` term in the reward the policy is
            trained on (1: the env's reward; the other terms always count fully).
        target_offset_mm: Largest offset of the baseline's target, mm (0: no offset action).
        privileged: Append the simulation's state
            (:func:`agents.training.privileged.privileged_features`) after the 10 entries, for an
            asymmetric critic (:mod:`agents.training.asymmetric`) whose policy never takes them
            as input.
    """

    def __init__(
        self,
        env: gym.Env,
        base: str = "p-controller-rate",
        scale: float = 0.3,
        time_weight: float = 1.0,
        target_offset_mm: float = 0.0,
        privileged: bool = False,
    ):
        from agents.p_controller import controller

        super().__init__(env)
        if not 0.0 <= float(scale) <= 2.0:
            raise ValueError(f"residual scale must be in [0, 2], got {scale}")
        if not 0.0 <= float(time_weight) <= 1.0:
            raise ValueError(f"time_weight must be in [0, 1], got {time_weight}")
        if not 0.0 <= float(target_offset_mm) <= 20.0:
            raise ValueError(f"target_offset_mm must be in [0, 20] mm, got {target_offset_mm}")
        if not action_names(scale, target_offset_mm):
            raise ValueError("a residual policy needs scale > 0 or target_offset_mm > 0")
        self.base_spec, self.scale, self.time_weight = base, float(scale), float(time_weight)
        self.target_offset_mm = float(target_offset_mm)
        self.base = controller(base)
        inner = env.observation_space
        if not isinstance(inner, spaces.Box) or inner.shape is None or len(inner.shape) != 1:
            raise ValueError("ResidualAction needs the vector observation (observe_depth=False)")
        self.privileged = bool(privileged)
        n_priv = 0
        if self.privileged:
            from agents.training.privileged import n_privileged

            n_priv = n_privileged()
        self.observation_space = spaces.Box(
            np.concatenate([inner.low, [-1.0], np.full(n_priv, -np.inf)]).astype(np.float32),
            np.concatenate([inner.high, [1.0], np.full(n_priv, np.inf)]).astype(np.float32),
            dtype=np.float32,
        )
        self._height = None
        n_act = len(action_names(self.scale, self.target_offset_mm))
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self._obs = None
        self._state = None
        self._start = True
        self._last = np.zeros(n_act, np.float32)
        self._preview = None

    def _observe(self, obs, info: dict) -> np.ndarray:
        # The baseline's action for this observation at the last offset, its latch untouched:
        # what it would do next unless the policy moves the offset (without an offset, exactly
        # the action it will take).
        self._obs = obs
        self._preview = self.base.predict(
            _offset_obs(obs, self._last, self.target_offset_mm),
            state=self._state,
            episode_start=np.array([self._start]),
            deterministic=True,
        )
        out = _augment(obs, np.asarray(self._preview[0], np.float32).reshape(1))
        if self.privileged:
            from agents.training.privileged import privileged_features

            period = self.env.unwrapped.world.control_dt
            out = np.concatenate([out, privileged_features(info, self._height, period)])
            self._height = float(info["true_height_mm"])
        return out

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._state, self._start = None, True
        self._last = np.zeros(self.action_space.shape, np.float32)
        self._height = None
        return self._observe(obs, info), info

    def step(self, action):
        action = np.asarray(action, np.float32).reshape(self.action_space.shape)
        if self.target_offset_mm == 0.0:
            base, self._state = self._preview  # the same inputs: no need to ask again
        else:
            base, self._state = self.base.predict(
                _offset_obs(self._obs, action, self.target_offset_mm),
                state=self._state,
                episode_start=np.array([self._start]),
                deterministic=True,
            )
        base = np.asarray(base, np.float32).reshape(1)
        self._start, self._last = False, action
        obs, reward, term, trunc, info = self.env.step(_combine(base, action, self.scale))
        reward = float(reward) - (1.0 - self.time_weight) * float(info["reward_time"])
        offset = (
            float(_offset_mm(action, 1, self.target_offset_mm)[0]) if self.target_offset_mm else 0.0
        )
        info = {**info, "base_action": float(base[0]), "target_offset_mm": offset}
        return self._observe(obs, info), reward, term, trunc, info


class ResidualAgent:
    """A trained residual policy with its baseline, as one agent (``predict`` like SB3's).

    Args:
        policy: The residual policy (an :class:`agents.loader.SB3Agent`, observations of 10).
        base: Spec of the baseline controller it was trained on.
        scale: The correction's scale it was trained with.
    """

    def __init__(self, policy, base: str, scale: float, target_offset_mm: float = 0.0) -> None:
        from agents.p_controller import controller

        self.policy, self.base_spec, self.scale = policy, base, float(scale)
        self.target_offset_mm = float(target_offset_mm)
        self.base = controller(base)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """Action(s) for observation(s) of Pour-v1: (9,) -> (1,), (n, 9) -> (n, 1).

        ``state`` is the baseline's latch and the last residual action (pass back what was
        returned).
        """
        obs = np.asarray(observation, np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        n_act = len(action_names(self.scale, self.target_offset_mm))
        latch, last = (None, np.zeros((len(obs), n_act), np.float32)) if state is None else state
        if episode_start is not None:
            last = np.where(np.asarray(episode_start, bool).reshape(-1, 1), 0.0, last)
        preview, preview_latch = self.base.predict(
            _offset_obs(obs, last, self.target_offset_mm), latch, episode_start, True
        )
        aug = np.concatenate([obs, np.asarray(preview, np.float32).reshape(len(obs), 1)], axis=1)
        res, _ = self.policy.predict(aug, deterministic=deterministic)
        res = np.asarray(res, np.float32).reshape(len(obs), n_act)
        if self.target_offset_mm == 0.0:
            base, latch = preview, preview_latch  # the same inputs: no need to ask again
        else:
            base, latch = self.base.predict(
                _offset_obs(obs, res, self.target_offset_mm), latch, episode_start, True
            )
        base = np.asarray(base, np.float32).reshape(len(obs), 1)
        corr = np.clip(res[:, :1], -1.0, 1.0) if self.scale > 0.0 else 0.0
        act = np.clip(base + self.scale * corr, -1.0, 1.0)
        return (act[0] if single else act), (latch, res)


def wrapper_spec(cfg: dict) -> tuple[str, dict] | None:
    """The ``(base, scale)`` kwargs of a config's residual ``env_wrapper``, or None.

    Accepts rl-zoo3's forms: a class path, or a list of ``{class path: kwargs}`` / paths.

    Raises:
        ValueError: on a wrapper other than :data:`WRAPPER` and the training devices of
            :mod:`agents.training.shaping` (this project trains no other).
    """
    spec = cfg.get("env_wrapper")
    if spec is None:
        return None
    items = spec if isinstance(spec, list) else [spec]
    found = None
    from agents.training.shaping import DEVICES

    for item in items:
        name, kwargs = next(iter(item.items())) if isinstance(item, dict) else (item, {})
        if name in DEVICES:
            continue  # a training device (agents.training.shaping), not the residual
        if name != WRAPPER:
            raise ValueError(
                f"env_wrapper {name!r} is not supported; valid: {', '.join([WRAPPER, *DEVICES])}"
            )
        found = dict(kwargs or {})
    return None if found is None else (WRAPPER, found)
