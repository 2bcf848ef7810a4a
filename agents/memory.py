"""Memory for a memoryless policy: the last ``k`` observations side by side.

A policy on one observation cannot tell a stream that has just stopped from one that never
started, nor the stop it decided a tenth of a second ago from the moment before it; one on the
last second of observations can. :class:`ObsHistory` builds that input (the oldest first, the
first observation repeated at the start of an episode: gymnasium's
``FrameStackObservation(env, k, padding_type="reset")`` flattened, so a policy trained in that
wrapper acts the same here), and :class:`HistoryAgent` runs a policy on it with the history as
the agent's ``state``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pour_gym.env import OBS_SPEC

N_OBS = len(OBS_SPEC)


def frames_of(n_inputs: int) -> int | None:
    """The number of stacked observations of a policy with ``n_inputs`` inputs (a multiple of
    the env's 9, at least 2 of them), or None."""
    k, rest = divmod(int(n_inputs), N_OBS)
    return k if rest == 0 and k >= 2 else None


class ObsHistory:
    """The last ``frames`` observations of one episode, flattened (``frames`` x 9, float32).

    Args:
        frames: Observations kept, >= 1 (one control period each).
    """

    def __init__(self, frames: int) -> None:
        if int(frames) < 1:
            raise ValueError(f"frames must be >= 1, got {frames}")
        self.frames = int(frames)
        self._buf = np.zeros((self.frames, N_OBS), np.float32)

    def reset(self, obs: np.ndarray) -> np.ndarray:
        """Start an episode: every slot holds its first observation."""
        self._buf[:] = np.asarray(obs, np.float32).reshape(N_OBS)
        return self.get()

    def push(self, obs: np.ndarray) -> np.ndarray:
        """Add a step's observation (the oldest drops out)."""
        self._buf[:-1] = self._buf[1:]
        self._buf[-1] = np.asarray(obs, np.float32).reshape(N_OBS)
        return self.get()

    def get(self) -> np.ndarray:
        return self._buf.reshape(-1).copy()


class HistoryAgent:
    """A policy on the last ``frames`` observations, called with one observation per step.

    ``state`` is the histories (one per env; pass back what was returned), restarted where
    ``episode_start`` is true or when ``state`` is None.

    Args:
        agent: An agent (SB3-like ``predict``) on ``frames`` x 9 inputs.
        frames: Observations it takes.
    """

    def __init__(self, agent, frames: int) -> None:
        self.agent, self.frames = agent, int(frames)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = observation["state"] if isinstance(observation, dict) else observation
        obs = np.asarray(obs, np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, N_OBS)
        starts = np.ones(len(obs), bool) if state is None else np.zeros(len(obs), bool)
        if episode_start is not None:
            starts |= np.asarray(episode_start, bool).reshape(-1)
        hist = state if state is not None else [ObsHistory(self.frames) for _ in obs]
        x = np.stack(
            [h.reset(o) if s else h.push(o) for h, o, s in zip(hist, obs, starts, strict=True)]
        )
        action, _ = self.agent.predict(x, deterministic=deterministic)
        action = np.asarray(action, np.float32).reshape(len(obs), -1)
        return (action[0] if single else action), hist


class FrameHistory(gym.ObservationWrapper):
    """The env's observation as the last ``frames`` of them, flattened (the input
    :class:`HistoryAgent` gives its policy, the same values in the same order): for training
    a policy on memory in ``pour-gym train`` (a config's ``env_wrapper``); its evaluations use
    it too, since it is the policy's input.

    Args:
        env: A ``Pour-v1`` env (the default observation of 9 entries).
        frames: Observations kept, >= 1 (one control period each).
    """

    def __init__(self, env: gym.Env, frames: int = 20) -> None:
        super().__init__(env)
        box = env.observation_space
        if box.shape != (N_OBS,):
            raise ValueError(f"FrameHistory takes the env's {N_OBS} entries, got {box.shape}")
        self._hist = ObsHistory(frames)
        self.frames = self._hist.frames
        self.observation_space = gym.spaces.Box(
            np.tile(box.low, self.frames), np.tile(box.high, self.frames), dtype=np.float32
        )

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self._hist.reset(obs), info

    def observation(self, observation):
        return self._hist.push(observation)
