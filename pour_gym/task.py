"""The pouring task: what is poured, from what, into what, to which height; sampling and checks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pour_gym.containers import BOTTLES, CUPS, get_bottle, get_cup
from pour_gym.liquids import LIQUIDS, get_liquid

#: The paper's ranges (Sec. 4.1): initial volume and target height.
PAPER_VOLUMES_ML = (200.0, 250.0, 300.0, 350.0, 400.0, 450.0, 500.0)
PAPER_TARGETS_MM = (20.0, 30.0, 40.0, 50.0, 60.0, 70.0)
#: The bottle must hold this much more than the pour needs (paper: at least 100 ml).
VOLUME_MARGIN_ML = 100.0
#: Targets must stay this far below the rim, mm.
RIM_MARGIN_MM = 20.0

TASK_KEYS = (
    "liquid",
    "bottle",
    "cup",
    "initial_volume_ml",
    "target_height_mm",
    "initial_cup_height_mm",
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
        usable = c.inner_height * 1e3 - RIM_MARGIN_MM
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
        need = float(c.volume_ml(self.target_height_mm) - c.volume_ml(self.initial_cup_height_mm))
        lo = need + VOLUME_MARGIN_ML
        if not lo <= self.initial_volume_ml <= b.capacity_ml:
            raise ValueError(
                f"initial_volume_ml must be in [{lo:.0f}, {b.capacity_ml:.0f}] ml: the pour needs "
                f"{need:.0f} ml plus {VOLUME_MARGIN_ML:.0f} ml margin, and bottle {self.bottle!r} "
                f"holds {b.capacity_ml:.0f} ml; got {self.initial_volume_ml}"
            )
        return self


def sample_task(rng: np.random.Generator, fixed: dict) -> Task:
    """Draw the unset parts of a task from the paper's ranges.

    Liquid, bottle and cup are uniform over the catalogs; volume and target are drawn from the
    paper's values under the paper's rule (volume >= needed volume + 100 ml).
    """
    liquid = fixed.get("liquid") or str(rng.choice(sorted(LIQUIDS)))
    bottle = fixed.get("bottle") or str(rng.choice(sorted(BOTTLES)))
    cup = fixed.get("cup") or str(rng.choice(sorted(CUPS)))
    pre = float(fixed.get("initial_cup_height_mm") or 0.0)
    c = get_cup(cup)
    vol = fixed.get("initial_volume_ml")
    tgt = fixed.get("target_height_mm")
    pairs = [
        (v, t)
        for v in ([vol] if vol is not None else PAPER_VOLUMES_ML)
        for t in ([tgt] if tgt is not None else PAPER_TARGETS_MM)
        if t > pre
        and v >= c.volume_ml(t) - c.volume_ml(pre) + VOLUME_MARGIN_ML
        and t <= c.inner_height * 1e3 - RIM_MARGIN_MM
    ]
    if not pairs:
        # Nothing in the paper's ranges fits the fixed values; validate() says why.
        v = vol if vol is not None else PAPER_VOLUMES_ML[-1]
        t = tgt if tgt is not None else PAPER_TARGETS_MM[0]
        return Task(liquid, bottle, cup, float(v), float(t), pre).validate()
    v, t = pairs[int(rng.integers(len(pairs)))]
    return Task(liquid, bottle, cup, float(v), float(t), pre).validate()
