"""The pouring task: what is poured, from what, into what, to which height; and how it is scored.

This module is the one place for the task's rules: which fills and targets are feasible (the
paper's ranges and margins, the containers' capacities), how a task is drawn, and how a pour is
scored (reward terms, the end of an episode, success). The env, the experiment grid and the
liquid models call it; none of them restates a rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pour_gym.world.catalog import BOTTLES, CUPS, LIQUIDS, get_bottle, get_cup, get_liquid
from pour_gym.world.geometry import Container

#: The paper's ranges (Sec. 4.1): initial volume and target height.
PAPER_VOLUMES_ML = (200.0, 250.0, 300.0, 350.0, 400.0, 450.0, 500.0)
PAPER_TARGETS_MM = (20.0, 30.0, 40.0, 50.0, 60.0, 70.0)
#: The gain tuning's pours (``pour-gym tune``): (liquid, bottle, cup, initial volume ml, target mm),
#: off the grid's 50 ml / 10 mm steps; training's held-out tasks avoid them too.
TUNING_POURS = (
    ("water", "small_opening", "blue", 375.0, 45.0),
    ("milk", "small_opening", "text", 275.0, 55.0),
    ("olive_oil", "wide_opening", "patterned", 425.0, 35.0),
    ("orange_juice", "small_opening", "patterned", 325.0, 25.0),
    ("carbonated_water", "wide_opening", "text", 475.0, 65.0),
    ("milk", "wide_opening", "blue", 425.0, 35.0),
    ("water", "small_opening", "patterned", 375.0, 45.0),
    ("milk", "small_opening", "blue", 325.0, 35.0),
    ("water", "wide_opening", "text", 225.0, 25.0),
    ("orange_juice", "wide_opening", "blue", 475.0, 55.0),
)
#: "The initial volume in the bottle should be at least 100 ml more than the target height"
#: (Sec. 4.1): more than the volume the target height takes in the cup, "to make sure the robot
#: does not pour all the liquid out".
VOLUME_MARGIN_ML = 100.0
#: Pre-filled cup (Sec. 4.6): "an initial amount of liquid in the cup ranging between 10-30 mm"
#: and "the target height was at least 10 mm more than the initial liquid amount".
PREFILL_RANGE_MM = (10.0, 30.0)
PREFILL_GAP_MM = 10.0
#: A drawn pre-fill (``initial_cup_height_mm=None``) is this likely to be non-zero; it is then
#: uniform in :data:`PREFILL_RANGE_MM`.
PREFILL_PROBABILITY = 0.5
#: Targets must stay this far below the rim, mm (the paper's 70 mm in 10 cm deep cups).
RIM_MARGIN_MM = 20.0

TASK_KEYS = (
    "liquid",
    "bottle",
    "cup",
    "initial_volume_ml",
    "target_height_mm",
    "initial_cup_height_mm",
)


def check_fill(bottle: Container, cup: Container, initial_volume_ml, initial_cup_height_mm):
    """The physical limits of a fill: the initial volume and pre-fill as floats (ml, mm).

    Raises:
        ValueError: on a volume outside [0, bottle capacity] or a pre-fill outside
            [0, cup inner height), naming the valid range.
    """
    vol = float(initial_volume_ml)
    if not np.isfinite(vol) or vol < 0 or vol > bottle.capacity_ml:
        raise ValueError(
            f"initial_volume_ml must be in [0, {bottle.capacity_ml:.0f}] ml (capacity of "
            f"bottle {bottle.name!r}), got {initial_volume_ml}"
        )
    pre = float(initial_cup_height_mm)
    if not np.isfinite(pre) or pre < 0 or pre >= cup.inner_height * 1e3:
        raise ValueError(
            f"initial_cup_height_mm must be in [0, {cup.inner_height * 1e3:.0f}) mm "
            f"(inner height of cup {cup.name!r}), got {initial_cup_height_mm}"
        )
    return vol, pre


def volume_needed_ml(cup: Container, target_height_mm: float, initial_cup_height_mm: float = 0.0):
    """Volume the pour must deliver to raise the cup from the pre-fill to the target, ml."""
    return float(cup.volume_ml(target_height_mm) - cup.volume_ml(initial_cup_height_mm))


def max_target_mm(cup: Container) -> float:
    """Highest allowed target in a cup, mm above its floor."""
    return cup.inner_height * 1e3 - RIM_MARGIN_MM


def feasible(cup: Container, volume_ml: float, target_mm: float, pre_mm: float = 0.0) -> bool:
    """Whether a volume, target and pre-fill obey the paper's rules (bottle capacity aside).

    The target lies above the pre-fill (by :data:`PREFILL_GAP_MM` when the cup is pre-filled)
    and at most :func:`max_target_mm`; the bottle holds the needed volume plus
    :data:`VOLUME_MARGIN_ML`.
    """
    gap = PREFILL_GAP_MM if pre_mm > 0 else 0.0
    return bool(
        target_mm > pre_mm + gap - 1e-9
        and target_mm > pre_mm
        and target_mm <= max_target_mm(cup)
        and volume_ml >= volume_needed_ml(cup, target_mm, pre_mm) + VOLUME_MARGIN_ML
    )


@dataclass(frozen=True)
class Task:
    """One pouring episode's setup.

    Attributes:
        liquid, bottle, cup: Catalog names.
        initial_volume_ml: Liquid in the bottle at the start, ml.
        target_height_mm: Target liquid height in the cup above its inner floor, mm.
        initial_cup_height_mm: Liquid already in the cup, mm.
    """

    liquid: str
    bottle: str
    cup: str
    initial_volume_ml: float
    target_height_mm: float
    initial_cup_height_mm: float = 0.0

    def validate(self) -> Task:
        """Raise ValueError, naming the valid values, if the task is impossible."""
        get_liquid(self.liquid)
        b = get_bottle(self.bottle)
        c = get_cup(self.cup)
        for k in ("initial_volume_ml", "target_height_mm", "initial_cup_height_mm"):
            if not np.isfinite(getattr(self, k)):
                raise ValueError(f"{k} must be finite, got {getattr(self, k)}")
        usable = max_target_mm(c)
        if not 0 < self.target_height_mm <= usable:
            raise ValueError(
                f"target_height_mm must be in (0, {usable:.0f}] mm for cup {self.cup!r} "
                f"({RIM_MARGIN_MM:.0f} mm below its rim), got {self.target_height_mm}"
            )
        if not 0 <= self.initial_cup_height_mm < self.target_height_mm:
            raise ValueError(
                f"initial_cup_height_mm must be in [0, target_height_mm={self.target_height_mm}) "
                f"mm, got {self.initial_cup_height_mm}"
            )
        need = volume_needed_ml(c, self.target_height_mm, self.initial_cup_height_mm)
        lo = need + VOLUME_MARGIN_ML
        if not lo <= self.initial_volume_ml <= b.capacity_ml:
            raise ValueError(
                f"initial_volume_ml must be in [{lo:.0f}, {b.capacity_ml:.0f}] ml: the pour needs "
                f"{need:.0f} ml plus {VOLUME_MARGIN_ML:.0f} ml margin, and bottle {self.bottle!r} "
                f"holds {b.capacity_ml:.0f} ml; got {self.initial_volume_ml}"
            )
        return self


def draw_pair(rng: np.random.Generator, cup: Container, volumes, targets, pre_mm: float = 0.0):
    """One (volume ml, target mm) pair, uniform over the feasible pairs of the given values.

    Returns:
        The pair, or None when no pair is feasible.
    """
    pairs = [
        (float(v), float(t))
        for v in volumes
        for t in targets
        if feasible(cup, float(v), float(t), pre_mm)
    ]
    if not pairs:
        return None
    return pairs[int(rng.integers(len(pairs)))]


#: A drawn task's volume and target: continuous over the paper's ranges (rounded to 1 ml and
#: 0.1 mm), never a pair of the grid's own values (:data:`PAPER_VOLUMES_ML` with
#: :data:`PAPER_TARGETS_MM`), so that the paper's grid is held out from what an agent trains on.
VOLUME_RANGE_ML = (200.0, 500.0)
TARGET_RANGE_MM = (20.0, 70.0)
_DRAWS = 200  # tries of a feasible off-grid pair before the rules are reported


def is_grid_pair(volume_ml: float, target_mm: float) -> bool:
    """Whether a volume and target are a pair of the paper's grid values."""
    return float(volume_ml) in PAPER_VOLUMES_ML and float(target_mm) in PAPER_TARGETS_MM


def sample_task(rng: np.random.Generator, fixed: dict) -> Task:
    """Draw the unset parts of a task from the paper's ranges.

    Liquid, bottle and cup are uniform over the catalogs; an unset pre-fill (None) is empty with
    probability 1 - :data:`PREFILL_PROBABILITY`, else uniform in the paper's 10-30 mm; an unset
    volume and target are uniform in :data:`VOLUME_RANGE_ML` and :data:`TARGET_RANGE_MM` (1 ml
    and 0.1 mm steps) under the paper's rules (:func:`feasible`), redrawn when they make a pair
    of the grid's own values (:func:`is_grid_pair`).
    """
    liquid = fixed.get("liquid") or str(rng.choice(sorted(LIQUIDS)))
    bottle = fixed.get("bottle") or str(rng.choice(sorted(BOTTLES)))
    cup = fixed.get("cup") or str(rng.choice(sorted(CUPS)))
    pre = fixed.get("initial_cup_height_mm", 0.0)
    if pre is None:
        pre = float(rng.uniform(*PREFILL_RANGE_MM)) if rng.random() < PREFILL_PROBABILITY else 0.0
    pre = float(pre)
    vol = fixed.get("initial_volume_ml")
    tgt = fixed.get("target_height_mm")
    pair = None
    if vol is not None and tgt is not None:
        pair = (vol, tgt)
    else:
        c = get_cup(cup)
        for _ in range(_DRAWS):
            v = vol if vol is not None else float(np.round(rng.uniform(*VOLUME_RANGE_ML)))
            t = tgt if tgt is not None else round(float(rng.uniform(*TARGET_RANGE_MM)), 1)
            if feasible(c, float(v), float(t), pre) and not is_grid_pair(v, t):
                pair = (v, t)
                break
    if pair is None:
        # Nothing in the paper's ranges fits the fixed values; validate() says why.
        pair = (
            vol if vol is not None else PAPER_VOLUMES_ML[-1],
            tgt if tgt is not None else PAPER_TARGETS_MM[0],
        )
    return Task(liquid, bottle, cup, float(pair[0]), float(pair[1]), pre).validate()


# ---------------------------------------------------------------------- scoring
#: Reward per mm of progress toward the target (a 10 mm approach is worth 1).
PROGRESS_PER_MM = 0.1
#: Reward per ml newly spilled.
SPILL_PER_ML = -0.2
#: Reward per control step.
TIME_PER_STEP = -0.01
#: Terminal reward of a perfect pour; it falls linearly to 0 at twice the tolerance.
TERMINAL_REWARD = 10.0
#: Precision: each step earns the change of PRECISION_REWARD * exp(-|error| / PRECISION_MM), so
#: an episode earns up to 10 for ending at the target, 3.7 at 1 mm off, 0.07 at 5 mm. Without
#: it the error is worth ~1 per mm, no more than 10 s of the time term, and a policy would trade
#: millimetres for seconds; the paper's measure is the millimetres. Paid as the height changes
#: (a potential difference, so the total depends only on the final error), not at the end.
PRECISION_REWARD = 10.0
PRECISION_MM = 1.0
#: Terminal reward of an overflow or a large spill.
FAILURE_REWARD = -10.0
#: The cup overflows when it holds this fraction of its capacity.
OVERFLOW_FRACTION = 0.98
#: The pour is over once the bottle is upright (within this angle, rad) and no liquid has been
#: in flight for :data:`QUIET_S` seconds: the state the paper measured with a ruler.
UPRIGHT_RAD = float(np.radians(2.0))
QUIET_S = 0.5
#: Poured: the cup gained this much (ml) or liquid is in flight.
POURED_ML = 1.0
REWARD_TERMS = (
    "reward_progress",
    "reward_precision",
    "reward_spill",
    "reward_time",
    "reward_terminal",
)


@dataclass(frozen=True)
class Scoring:
    """The success criteria of a pour.

    Attributes:
        success_tolerance_mm: Largest |true - target| of a successful pour, mm.
        max_spill_ml: Largest spill of a successful pour, ml.
        max_spill_end_ml: A spill above this ends the episode, ml.
    """

    success_tolerance_mm: float = 5.0
    max_spill_ml: float = 5.0
    max_spill_end_ml: float = 50.0


@dataclass(frozen=True)
class Outcome:
    """One control step's score.

    Attributes:
        terms: Reward terms (:data:`REWARD_TERMS`), summed into the reward.
        terminated: The episode ended (pour over, overflow or large spill).
        success: The pour is over within tolerance and with little spill.
        error_mm: |true - target| height, mm.
    """

    terms: dict
    terminated: bool
    success: bool
    error_mm: float

    @property
    def reward(self) -> float:
        return float(sum(self.terms.values()))


class PourScore:
    """Scores one episode step by step from the ground truth (never seen by the agent).

    Args:
        target_height_mm: The task's target, mm.
        cup_capacity_ml: The cup's capacity, ml.
        scoring: Success criteria.
    """

    def __init__(self, target_height_mm: float, cup_capacity_ml: float, scoring: Scoring) -> None:
        self.target = float(target_height_mm)
        self.capacity_ml = float(cup_capacity_ml)
        self.scoring = scoring

    def reset(self, true_height_mm: float, cup_ml: float, spilled_ml: float) -> dict:
        """Start the episode; returns the zero reward terms."""
        self._prev_error = abs(true_height_mm - self.target)
        self._prev_spill = spilled_ml
        self._cup_start_ml = cup_ml
        self.poured = False
        self._quiet_s = 0.0
        return dict.fromkeys(REWARD_TERMS, 0.0)

    def step(self, true_height_mm: float, volumes, wrist_angle: float, dt: float) -> Outcome:
        """Score a control step of ``dt`` s from the true height (mm), the region volumes (ml)
        and the wrist angle (rad)."""
        sc = self.scoring
        err = abs(true_height_mm - self.target)
        terms = {
            "reward_progress": PROGRESS_PER_MM * (self._prev_error - err),
            "reward_precision": PRECISION_REWARD
            * float(np.exp(-err / PRECISION_MM) - np.exp(-self._prev_error / PRECISION_MM)),
            "reward_spill": SPILL_PER_ML * (volumes.spilled_ml - self._prev_spill),
            "reward_time": TIME_PER_STEP,
            "reward_terminal": 0.0,
        }
        self._prev_error, self._prev_spill = err, volumes.spilled_ml
        if volumes.cup_ml > self._cup_start_ml + POURED_ML or volumes.flight_ml > 0:
            self.poured = True
        self._quiet_s = self._quiet_s + dt if volumes.flight_ml == 0 else 0.0
        overflow = volumes.cup_ml >= OVERFLOW_FRACTION * self.capacity_ml
        big_spill = volumes.spilled_ml > sc.max_spill_end_ml
        over = self.poured and wrist_angle < UPRIGHT_RAD and self._quiet_s >= QUIET_S - 1e-9
        terminated = bool(overflow or big_spill or over)
        success = bool(
            over
            and not overflow
            and err <= sc.success_tolerance_mm
            and volumes.spilled_ml <= sc.max_spill_ml
        )
        if overflow or big_spill:
            terms["reward_terminal"] = FAILURE_REWARD
        elif terminated:
            terms["reward_terminal"] = max(
                0.0, TERMINAL_REWARD * (1.0 - err / (2.0 * sc.success_tolerance_mm))
            )
        return Outcome(terms, terminated, success, err)
