"""The paper's controller (Do & Burgard, Sec. 3.3): proportional wrist velocity on the remaining
height, with the paper's policies around it.

* no liquid detected yet -> tilt slowly (``search_speed``);
* no fresh measurement -> hold the angle;
* liquid detected but no longer rising (filtered rate below ``min_rate_mm_s``) while short of
  the target -> tilt slowly again, as when nothing was detected (the P-term alone would keep
  turning back inside the slow band and end the pour short);
* target reached (remaining <= ``stop_margin_mm``) -> rotate back to the start at full speed;
* otherwise -> wrist speed ``kp`` x (remaining height - ``slow_band_mm``), clipped to [-1, 1]
  of the maximum: far from the target the bottle tilts further (more flow), within the band it
  tilts back in proportion (less flow), so the flow dies down as the height nears the target.

Same call shape as a stable-baselines3 model, so the evaluator treats both alike. The defaults
are the tuned values in ``configs/p_controller.yml`` (``python -m agents.tune``).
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
    """P-controller baseline for Pour-v0.

    Attributes:
        kp: Wrist speed per mm of remaining height, fraction of max speed per mm.
        slow_band_mm: Remaining height below which the P-term turns the bottle back, mm.
        search_speed: Wrist speed before any liquid is detected, fraction of max speed.
        stop_margin_mm: Rotate back once the estimated remaining height is at most this, mm.
        min_rate_mm_s: Below this filtered rise rate the pour counts as stalled, mm/s.
    """

    kp: float = _tuned().get("kp", 0.05)
    slow_band_mm: float = _tuned().get("slow_band_mm", 10.0)
    search_speed: float = _tuned().get("search_speed", 0.3)
    stop_margin_mm: float = _tuned().get("stop_margin_mm", 2.0)
    min_rate_mm_s: float = _tuned().get("min_rate_mm_s", 1.0)

    def _act(self, o: np.ndarray, done: bool) -> tuple[float, bool]:
        est, rate, remaining, valid, age = o[0], o[1], o[3], o[6] > 0.5, o[7]
        if done or (remaining <= self.stop_margin_mm and (valid or est > 0)):
            return -1.0, True
        if est <= 0.0 and not valid:
            return self.search_speed, False
        if not valid or age > 0:
            return 0.0, False
        v = float(np.clip(self.kp * (remaining - self.slow_band_mm), -1.0, 1.0))
        if rate < self.min_rate_mm_s:
            v = max(v, self.search_speed)
        return v, False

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
