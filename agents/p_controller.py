"""The paper's controller (Do & Burgard, Sec. 3.3): proportional control of the wrist velocity on
the remaining height, with the paper's policies around it.

The proportional law is written as a cascade, because the wrist velocity drives the *flow*, not
the height: the remaining height sets a desired rise rate (``kh`` x remaining, capped at
``max_rate_mm_s``), and the wrist velocity is proportional to the rate error (``kv`` x (desired
- filtered rate)). Far from the target the bottle tilts on until the liquid rises fast; near it
the bottle turns back so the flow dies down as the height arrives. Around it:

* no liquid detected yet -> tilt slowly (``search_speed``);
* no fresh measurement -> hold the angle;
* target reached -> rotate back to the start at full speed. "Reached" anticipates the liquid
  still on its way (the flow delay the paper blames for over-pouring): remaining <=
  ``stop_margin_mm`` + ``lead_s`` x the filtered rise rate.

Same call shape as a stable-baselines3 model, so the evaluator treats both alike. The defaults
are the tuned values in ``agents/p_controller.yml`` (``pour-gym tune``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

TUNED_FILE = Path(__file__).with_name("p_controller.yml")


def _tuned() -> dict:
    if TUNED_FILE.exists():
        return yaml.safe_load(TUNED_FILE.read_text())["gains"]
    return {}


@dataclass
class PController:
    """P-controller baseline for Pour-v0 (actions are fractions of the maximum wrist speed).

    Attributes:
        kh: Desired rise rate per mm of remaining height, 1/s.
        kv: Wrist speed per mm/s of rate error, fraction of max speed per (mm/s).
        max_rate_mm_s: Cap on the desired rise rate, mm/s.
        search_speed: Wrist speed before any liquid is detected, fraction of max speed.
        stop_margin_mm: Rotate back once the remaining height is at most this (plus the lead), mm.
        lead_s: Anticipation of the stop, s of the current rise rate.
    """

    kh: float = _tuned().get("kh", 0.5)
    kv: float = _tuned().get("kv", 0.03)
    max_rate_mm_s: float = _tuned().get("max_rate_mm_s", 15.0)
    search_speed: float = _tuned().get("search_speed", 0.15)
    stop_margin_mm: float = _tuned().get("stop_margin_mm", 1.0)
    lead_s: float = _tuned().get("lead_s", 0.3)

    def _act(self, o: np.ndarray, done: bool) -> tuple[float, bool]:
        est, rate, remaining, valid, age = o[0], o[1], o[3], o[6] > 0.5, o[7]
        stop = self.stop_margin_mm + self.lead_s * max(rate, 0.0)
        if done or (remaining <= stop and (valid or est > 0)):
            return -1.0, True
        if est <= 0.0 and not valid:
            return self.search_speed, False
        if not valid or age > 0:
            return 0.0, False
        desired = min(self.kh * remaining, self.max_rate_mm_s)
        return float(np.clip(self.kv * (desired - rate), -1.0, 1.0)), False

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """Action(s) for observation(s): (9,) -> (1,), (n, 9) -> (n, 1); Dict obs use "state".

        ``state`` latches "target reached" per environment (pass back what was returned; it is
        cleared where ``episode_start`` is true).
        """
        obs = observation["state"] if isinstance(observation, dict) else observation
        obs = np.asarray(obs, dtype=np.float64)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        done = np.zeros(len(obs), bool) if state is None else np.asarray(state, bool).copy()
        if episode_start is not None:
            done &= ~np.asarray(episode_start, bool).reshape(-1)
        actions = np.zeros((len(obs), 1), np.float32)
        for i, o in enumerate(obs):
            actions[i, 0], done[i] = self._act(o, bool(done[i]))
        return (actions[0] if single else actions), done
