"""The baseline controllers for Pour-v1.

:class:`PController` is the paper's (Do & Burgard, Sec. 3.3), read literally: proportional
control of the wrist on the remaining height, i.e. the wrist's angular velocity is ``kp`` x
(target - estimated height). Far from the target the bottle tilts on, near it the tilt slows
("reduces the amount poured as the liquid height approaches the target height"), but the
bottle is never turned back before the target: liquid flows at the angle reached until the
stop, so the delay of the stop over-pours, as the paper reports. The paper's policies around it:

* no liquid detected yet -> tilt slowly (``search_speed``); for the paper's law also while the
  measured height does not rise (filtered rate below ``flow_rate_mm_s``): a pre-filled cup
  shows a height before any liquid arrives, and the small gain alone would take minutes to
  tilt the bottle from upright to the onset;
* no fresh measurement -> hold the angle, for at most ``hold_timeout_s``; then tilt slowly again
  (ours: a spurious reading followed by invalid frames must not freeze the episode);
* target reached (remaining <= 0) -> rotate the bottle back to its start at full speed.

Two variants are ours, not the paper's:

* :class:`RateController` (``PController.rate_cascade()``, ``--agent p-controller-rate``): the
  remaining height sets a desired rise rate (``kh`` x remaining, capped at ``max_rate_mm_s``)
  and the wrist velocity is proportional to the rate error (``kv`` x (desired - filtered
  rate)), so near the target the bottle turns back before the stop and the flow dies down.
* :class:`LeadController` (``PController.anticipating()``, ``--agent p-controller-lead``): the
  rate cascade with a stop that anticipates the liquid still on its way (remaining <=
  ``stop_margin_mm`` + ``lead_s`` x the filtered rise rate).

All have the call shape of a stable-baselines3 model, so the evaluator treats all agents alike.
Their defaults are the tuned values in ``agents/p_controller.yml`` (``pour-gym tune``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from pour_gym.env import OBS_INDEX as OBS

TUNED_FILE = Path(__file__).with_name("p_controller.yml")


def _tuned(kind: str) -> dict:
    if TUNED_FILE.exists():
        return (yaml.safe_load(TUNED_FILE.read_text()) or {}).get(kind, {}).get("gains", {})
    return {}


def rate_command(
    kh: float, kv: float, max_rate_mm_s: float, min_rate_mm_s: float, rate: float, remaining: float
) -> float:
    """The rate cascade's law (:class:`RateController`, and the privileged teacher's): the
    desired rise rate ``kh`` x ``remaining`` (mm) within [``min_rate_mm_s``,
    ``max_rate_mm_s``], and the wrist speed ``kv`` x (desired - ``rate``), fraction of max
    speed (unclipped)."""
    desired = max(min(kh * remaining, max_rate_mm_s), min_rate_mm_s)
    return kv * (desired - rate)


def lead_stop(remaining: float, rate: float, margin_mm: float, lead_s: float) -> bool:
    """The anticipating stop (:class:`LeadController`, and the privileged teacher's): the
    remaining height (mm) is at most ``margin_mm`` plus ``lead_s`` of the rise rate (mm/s)."""
    return remaining <= margin_mm + lead_s * max(rate, 0.0)


def parse_options(text: str, fields, what: str) -> dict:
    """``key=value,...`` as a dict of floats, every key one of ``fields`` (the options of a
    controller spec, of ``pour-gym distill --teacher``).

    Raises:
        ValueError: naming the valid keys, or the value that is no number.
    """
    out = {}
    for item in filter(None, text.split(",")):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or key not in fields:
            raise ValueError(
                f"bad {what} option {item!r}; valid: key=value with key one of {', '.join(fields)}"
            )
        try:
            out[key] = float(value)
        except ValueError:
            raise ValueError(f"{what} option {key} must be a number, got {value!r}") from None
    return out


class _Baseline:
    """The policies around a control law, and the SB3-like ``predict``."""

    search_speed: float
    hold_timeout_s: float

    def _law(self, est: float, rate: float, remaining: float) -> float:
        raise NotImplementedError

    def _reached(self, rate: float, remaining: float) -> bool:
        raise NotImplementedError

    def _act(self, o: np.ndarray, done: bool) -> tuple[float, bool]:
        est, rate = o[OBS["estimated_height"]], o[OBS["estimated_rate"]]
        remaining = o[OBS["remaining_height"]]
        valid, age = o[OBS["measurement_valid"]] > 0.5, o[OBS["measurement_age"]]
        if done or (self._reached(rate, remaining) and (valid or est > 0)):
            return -1.0, True
        if est <= 0.0 and not valid:
            return self.search_speed, False
        if not valid:
            # No fresh height this step. (The age of a fresh one is the loop delay, never 0.)
            return (0.0 if age < self.hold_timeout_s else self.search_speed), False
        return float(np.clip(self._law(est, rate, remaining), -1.0, 1.0)), False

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


@dataclass
class PController(_Baseline):
    """The paper's P-controller (actions are fractions of the maximum wrist speed).

    Attributes:
        kp: Wrist speed per mm of remaining height, fraction of max speed per mm.
        search_speed: Wrist speed while no liquid is seen arriving, fraction of max speed.
        flow_rate_mm_s: Filtered rise rate below which no liquid is seen arriving, mm/s.
        hold_timeout_s: Longest hold without a fresh measurement before searching again, s.
    """

    kp: float = _tuned("paper").get("kp", 0.0005)
    search_speed: float = _tuned("paper").get("search_speed", 0.08)
    flow_rate_mm_s: float = _tuned("paper").get("flow_rate_mm_s", 1.0)
    hold_timeout_s: float = _tuned("paper").get("hold_timeout_s", 2.0)

    def _law(self, est, rate, remaining):
        if rate < self.flow_rate_mm_s:
            return max(self.kp * remaining, self.search_speed)
        return self.kp * remaining

    def _reached(self, rate, remaining):
        return remaining <= 0.0

    @staticmethod
    def rate_cascade(**gains) -> RateController:
        """Our rate cascade (not the paper's), with its tuned gains."""
        return RateController(**gains)

    @staticmethod
    def anticipating(**gains) -> LeadController:
        """Our anticipating rate cascade (not the paper's), with its tuned gains."""
        return LeadController(**gains)


@dataclass
class RateController(_Baseline):
    """The rate cascade (ours; see the module docstring): the paper's policies around a law
    that turns the bottle back before the target as the measured rise rate exceeds a desired
    one.

    Attributes:
        kh: Desired rise rate per mm of remaining height, 1/s.
        kv: Wrist speed per mm/s of rate error, fraction of max speed per (mm/s).
        max_rate_mm_s: Cap on the desired rise rate, mm/s.
        min_rate_mm_s: Floor on the desired rise rate until the stop, mm/s (0, the default:
            none, the flow dies down before the stop; above 0 the bottle still pours at
            about that rise rate when the stop comes, in every cup alike).
        search_speed: Wrist speed before any liquid is detected, fraction of max speed.
        hold_timeout_s: Longest hold without a fresh measurement before searching again, s.
    """

    kh: float = _tuned("rate").get("kh", 0.3)
    kv: float = _tuned("rate").get("kv", 0.02)
    max_rate_mm_s: float = _tuned("rate").get("max_rate_mm_s", 15.0)
    min_rate_mm_s: float = 0.0
    search_speed: float = _tuned("rate").get("search_speed", 0.15)
    hold_timeout_s: float = _tuned("rate").get("hold_timeout_s", 2.0)

    def _law(self, est, rate, remaining):
        return rate_command(
            self.kh, self.kv, self.max_rate_mm_s, self.min_rate_mm_s, rate, remaining
        )

    def _reached(self, rate, remaining):
        return remaining <= 0.0


@dataclass
class LeadController(RateController):
    """The anticipating rate cascade (ours; see the module docstring): the rate cascade with
    gains of its own and a stop that anticipates the liquid on its way.

    Attributes:
        stop_margin_mm: Rotate back once the remaining height is at most this (plus the lead), mm.
        lead_s: Anticipation of the stop, s of the current rise rate.
    """

    kh: float = _tuned("lead").get("kh", 0.6)
    kv: float = _tuned("lead").get("kv", 0.02)
    max_rate_mm_s: float = _tuned("lead").get("max_rate_mm_s", 15.0)
    search_speed: float = _tuned("lead").get("search_speed", 0.15)
    hold_timeout_s: float = _tuned("lead").get("hold_timeout_s", 2.0)
    stop_margin_mm: float = _tuned("lead").get("stop_margin_mm", 1.0)
    lead_s: float = _tuned("lead").get("lead_s", 0.3)

    def _reached(self, rate, remaining):
        return lead_stop(remaining, rate, self.stop_margin_mm, self.lead_s)


#: The controllers by agent spec name (``pour-gym evaluate --agent NAME[:key=value,...]``).
CONTROLLERS = {
    "p-controller": PController,
    "p-controller-rate": RateController,
    "p-controller-lead": LeadController,
}


def controller(spec: str) -> _Baseline:
    """A controller from its agent spec, ``name[:key=value,...]`` (options override gains).

    Raises:
        ValueError: on an unknown name or option, naming the valid ones.
    """
    name, _, opts = spec.partition(":")
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {spec!r}; valid: {', '.join(CONTROLLERS)}")
    cls = CONTROLLERS[name]
    return cls(**parse_options(opts, [f.name for f in dataclasses.fields(cls)], name))
