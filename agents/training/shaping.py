"""Training devices that leave the task's optimum unchanged: potential-based shaping of the
search, and a curriculum of tilted starts. Each is a Gymnasium wrapper, named in a config's
``env_wrapper`` (rl-zoo3's format), off unless named, and never used by evaluation (which
makes ``Pour-v1`` itself).

* :class:`SearchShaping` adds ``F = gamma * Phi(s') - Phi(s)`` (Ng, Harada & Russell 1999) with
  the learner's own ``gamma``: a potential that grows with the wrist's tilt toward the stream's
  onset, latched once liquid has left the bottle (so it pays for finding the stream, and for
  nothing after). Its discounted episode sum is ``gamma^T Phi(s_T) - Phi(s_0)`` whatever the
  agent does, so the optimal policy of the task's reward is the optimal policy of the shaped
  one; ``info["reward_shaping"]`` reports it apart from the task's terms.
* :class:`PrivilegedEntries` appends the simulation's state (:mod:`agents.training.privileged`)
  to a plain policy's observation, for an asymmetric critic (``policy:
  agents.training.asymmetric.AsymmetricPolicy`` with ``actor_inputs`` the env's own entries):
  the actor never takes them, and the exported policy acts on the env's observation alone.
* :class:`TiltedStarts` starts each episode tilted (``reset(options={"wrist_angle_rad": a})``),
  ``a`` drawn uniformly below a bound that decays linearly to 0 (upright, the task's own start)
  over the wrapper's first ``decay_steps`` steps.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from agents.memory import FrameHistory

#: The potential's full value at and past ``onset_rad``.
DEFAULT_SCALE = 1.0
#: Below every bottle's stream onset (1.3-1.6 rad): the potential is full before any pours.
DEFAULT_ONSET_RAD = 1.2
#: Liquid out of the bottle that latches the potential, ml.
POURED_ML = 0.5


class SearchShaping(gym.Wrapper):
    """Potential-based shaping of the search for the stream.

    ``Phi(s) = scale * min(angle / onset_rad, 1)`` until liquid has left the bottle (its
    volume ``POURED_ML`` below the episode's start), then the value it had when it did, held
    for the rest of the episode; 0 in a terminal state (the absorbing state's potential), so a
    terminated episode's discounted shaping sums to ``-Phi(s_0)``.

    Args:
        env: A ``Pour-v1`` env.
        gamma: The learner's discount (the config's ``gamma``).
        scale: The potential at the onset (reward units).
        onset_rad: The tilt at which the potential is full, rad.
    """

    def __init__(
        self,
        env: gym.Env,
        gamma: float = 0.99,
        scale: float = DEFAULT_SCALE,
        onset_rad: float = DEFAULT_ONSET_RAD,
    ) -> None:
        super().__init__(env)
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        if onset_rad <= 0.0:
            raise ValueError(f"onset_rad must be > 0 rad, got {onset_rad}")
        self.gamma, self.scale, self.onset_rad = float(gamma), float(scale), float(onset_rad)
        self._phi = 0.0
        self._latched: float | None = None
        self._start_ml = 0.0

    def _potential(self, info: dict) -> float:
        if self._latched is not None:
            return self._latched
        phi = self.scale * min(max(info["wrist_angle_rad"], 0.0) / self.onset_rad, 1.0)
        if info["bottle_ml"] < self._start_ml - POURED_ML:
            self._latched = phi
        return phi

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._latched = None
        self._start_ml = info["bottle_ml"]
        self._phi = self._potential(info)
        return obs, {**info, "reward_shaping": 0.0, "potential": self._phi}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        phi = 0.0 if terminated else self._potential(info)
        shaping = self.gamma * phi - self._phi
        self._phi = phi
        return (
            obs,
            float(reward) + shaping,
            terminated,
            truncated,
            {**info, "reward_shaping": shaping, "potential": phi},
        )


class PrivilegedEntries(gym.ObservationWrapper):
    """The observation with the privileged entries after it (:func:`n_privileged` more), for
    the critic of an asymmetric policy only (its ``actor_inputs``: the env's entries)."""

    def __init__(self, env: gym.Env) -> None:
        from agents.training.privileged import n_privileged

        super().__init__(env)
        box = env.observation_space
        n = n_privileged()
        self.observation_space = gym.spaces.Box(
            np.concatenate([box.low, np.full(n, -np.inf, np.float32)]),
            np.concatenate([box.high, np.full(n, np.inf, np.float32)]),
            dtype=np.float32,
        )
        self._height: float | None = None
        self._info: dict = {}

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._height, self._info = None, info
        return self.observation(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._info = info
        return self.observation(obs), reward, terminated, truncated, info

    def observation(self, observation):
        from agents.training.privileged import privileged_features

        period = self.env.unwrapped.world.control_dt
        extra = privileged_features(self._info, self._height, period)
        self._height = float(self._info["true_height_mm"])
        return np.concatenate([np.asarray(observation, np.float32), extra])


class TiltedStarts(gym.Wrapper):
    """A curriculum of tilted starts decaying to upright ones.

    At each reset the wrist starts at an angle drawn uniformly in ``[0, b]``, with
    ``b = max_angle_rad * (1 - n / decay_steps)`` after ``n`` steps of this wrapper, 0 from
    ``decay_steps`` on.

    Args:
        env: A ``Pour-v1`` env.
        max_angle_rad: The first bound, rad (at most the env's 1.2 rad).
        decay_steps: Steps of this env over which the bound falls to 0.
    """

    def __init__(self, env: gym.Env, max_angle_rad: float = 1.2, decay_steps: int = 200_000):
        super().__init__(env)
        if not 0.0 <= max_angle_rad <= 1.2:
            raise ValueError(f"max_angle_rad must be in [0, 1.2] rad, got {max_angle_rad}")
        if int(decay_steps) < 1:
            raise ValueError(f"decay_steps must be >= 1, got {decay_steps}")
        self.max_angle_rad, self.decay_steps = float(max_angle_rad), int(decay_steps)
        self.steps = 0

    @property
    def bound_rad(self) -> float:
        """Today's bound of the start angle, rad."""
        return self.max_angle_rad * max(0.0, 1.0 - self.steps / self.decay_steps)

    def reset(self, *, seed=None, options=None):
        # The angle is an option of this very reset, so it is drawn before it: from the env's
        # generator, or on a seeded reset from a generator of that seed (the same seed, the
        # same start).
        rng = self.env.unwrapped.np_random if seed is None else np.random.default_rng(seed)
        bound = self.bound_rad
        angle = float(rng.uniform(0.0, bound)) if bound > 0 else 0.0
        options = {**(options or {}), "wrist_angle_rad": angle}
        obs, info = self.env.reset(seed=seed, options=options)
        return obs, {**info, "start_angle_rad": angle}

    def step(self, action):
        self.steps += 1
        return self.env.step(action)


def discounted_sum(rewards, gamma: float) -> float:
    """``sum_t gamma^t r_t``."""
    r = np.asarray(rewards, float)
    return float(np.sum(r * gamma ** np.arange(len(r))))


#: The training devices a config's ``env_wrapper`` may name, by class path
#: (``agents.memory.FrameHistory``: the last observations as the policy's input).
DEVICES = {
    "agents.training.shaping.SearchShaping": SearchShaping,
    "agents.training.shaping.TiltedStarts": TiltedStarts,
    "agents.training.shaping.PrivilegedEntries": PrivilegedEntries,
    "agents.memory.FrameHistory": FrameHistory,
}
#: The devices that shape the observation the model takes, not the task: a run's held-out
#: evaluations apply them too (the reward's and the start's never).
OBS_DEVICES = ("agents.memory.FrameHistory", "agents.training.shaping.PrivilegedEntries")


def observation_devices(devices: list[tuple[str, dict]] | None) -> list[tuple[str, dict]]:
    """Those of ``devices`` (:func:`devices_of`) in :data:`OBS_DEVICES`, in order."""
    return [(name, kw) for name, kw in devices or [] if name in OBS_DEVICES]


def devices_of(cfg: dict) -> list[tuple[str, dict]]:
    """The training devices a config entry names in its ``env_wrapper`` (rl-zoo3's forms: a
    class path, or a list of ``{class path: kwargs}`` / paths), in order, each with its
    kwargs; :class:`SearchShaping` given the config's ``gamma`` (SB3's default 0.99) unless it
    names its own."""
    spec = cfg.get("env_wrapper")
    items = [] if spec is None else (spec if isinstance(spec, list) else [spec])
    found = []
    for item in items:
        name, kwargs = next(iter(item.items())) if isinstance(item, dict) else (item, {})
        if name in DEVICES:
            kwargs = dict(kwargs or {})
            if DEVICES[name] is SearchShaping:
                kwargs.setdefault("gamma", float(cfg.get("gamma", 0.99)))
            found.append((name, kwargs))
    return found


def wrap_devices(env: gym.Env, devices: list[tuple[str, dict]]) -> gym.Env:
    """``env`` in each device of :func:`devices_of`, the first innermost."""
    for name, kwargs in devices:
        env = DEVICES[name](env, **kwargs)
    return env
