"""A privileged teacher for distillation (:mod:`agents.training.distill`): a rate cascade on the
simulation's true state, which no deployed agent can see.

It reads the env's ``info`` (the cup's and the stream's true volumes) and the cup's geometry,
not the camera: the height the liquid already poured will reach (the cup's volume plus the
liquid in flight, through the cup's height function), and that height's rise rate, without the
camera's delay or its blindness to shallow transparent liquids. On the flow liquid it pours the
32 held-out tasks (``agents.training.EVAL_TASKS``) to 0.18 mm mean abs error in 13 s, every pour a
success (the camera-fed cascades: 4.1-5.9 mm in 27-28 s); it is a teacher, not an agent:
``pour-gym evaluate`` cannot run it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.p_controller import lead_stop, rate_command


@dataclass
class PrivilegedTeacher:
    """The wrist command from the true state: tilt at ``search_speed`` until liquid flows, then
    a rate cascade (desired rise rate ``kh`` x remaining, within [``min_rate_mm_s``,
    ``max_rate_mm_s``]; wrist speed ``kv`` x the rate error), and the bottle back at full speed
    once the committed height plus ``lead_s`` of its rate reaches the target (or, while the
    stream has died down, comes within ``hover_mm``). The stop is kept: the committed height
    never falls.

    Attributes:
        kh: Desired rise rate per mm of remaining height, 1/s.
        kv: Wrist speed per mm/s of rate error, fraction of max speed per (mm/s).
        max_rate_mm_s: Cap on the desired rise rate, mm/s.
        min_rate_mm_s: Floor on the desired rise rate until the stop, mm/s: the bottle still
            pours when it stops, so a student sees the stop coming and never a stalled stream.
        search_speed: Wrist speed until liquid flows, fraction of max speed.
        lead_s: Anticipation of the stop, s of the committed height's rise rate (the
            actuation delay and the bottle's turn back).
        hover_mm: Stop when the stream has died down (rise below 1 mm/s) this close to the
            target, mm: the labels then end a stalled pour instead of nudging it for seconds.
        stall_speed: Least wrist speed while the stream has died down short of the target
            (beyond ``hover_mm``), fraction of max speed (0: none, the cascade's own command).
            A clear "tilt on" there sounds right but gave the student more stalled pours on
            the flow grid (22 time-outs of 290 at 0.15, 10 without).
        approach_rad: Wrist angle from which the search slows to ``approach_speed``, rad.
        approach_speed: Wrist speed of the search past ``approach_rad``, fraction of max
            speed: the onset of the stream comes at 1.3-1.6 rad, where the camera does not yet
            see it, so a student that cannot tell when it starts meets it slowly.
    """

    kh: float = 0.6
    kv: float = 0.02
    max_rate_mm_s: float = 15.0
    min_rate_mm_s: float = 3.0
    search_speed: float = 0.3
    lead_s: float = 0.3
    hover_mm: float = 2.5
    stall_speed: float = 0.0
    approach_rad: float = 1.1
    approach_speed: float = 0.15

    def reset(self, cup, period_s: float) -> None:
        """Start an episode.

        Args:
            cup: The episode's :class:`pour_gym.world.geometry.Container` (``height_mm``).
            period_s: Control period, s.
        """
        self._cup, self._dt = cup, float(period_s)
        self._last: float | None = None
        self._flowing = self._stopped = False

    def act(self, info: dict) -> float:
        """The action (fraction of max wrist speed, in [-1, 1]) for a step's ``info``."""
        committed = float(self._cup.height_mm(info["cup_ml"] + info["in_flight_ml"]))
        rate = 0.0 if self._last is None else (committed - self._last) / self._dt
        self._last = committed
        remaining = float(info["target_height_mm"]) - committed
        self._flowing |= info["in_flight_ml"] > 0.5 or rate > 0.5
        stalled = self._flowing and rate < 1.0 and remaining <= self.hover_mm
        self._stopped |= stalled or lead_stop(remaining, rate, 0.0, self.lead_s)
        if self._stopped:
            return -1.0
        if not self._flowing:
            slow = info["wrist_angle_rad"] >= self.approach_rad
            return self.approach_speed if slow else self.search_speed
        act = rate_command(
            self.kh, self.kv, self.max_rate_mm_s, self.min_rate_mm_s, rate, remaining
        )
        if rate < 1.0:
            act = max(act, self.stall_speed)
        return float(np.clip(act, -1.0, 1.0))
