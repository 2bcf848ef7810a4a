"""The privileged state an asymmetric critic sees (:mod:`agents.training.asymmetric`): entries built
from the env's ``info``, which the policy never takes as input.
"""

from __future__ import annotations

import numpy as np

#: Privileged entries appended to the observation, with their scale (value / scale is what the
#: critic gets, O(1) before the running normalisation).
PRIVILEGED = (
    ("true_remaining_mm", 10.0),  # target minus the true height
    ("true_rate_mm_s", 10.0),  # change of the true height over the last control step
    ("in_flight_ml", 10.0),
    ("bottle_ml", 100.0),
)


def _onehots() -> tuple[tuple[str, tuple[str, ...]], ...]:
    from pour_gym.world.catalog import BOTTLES, CUPS, LIQUIDS

    return (("liquid", tuple(LIQUIDS)), ("bottle", tuple(BOTTLES)), ("cup", tuple(CUPS)))


def n_privileged() -> int:
    """Number of privileged entries: :data:`PRIVILEGED` and a one-hot of the liquid, the bottle
    and the cup."""
    return len(PRIVILEGED) + sum(len(names) for _, names in _onehots())


def privileged_features(info: dict, last_height_mm: float | None, period_s: float) -> np.ndarray:
    """The privileged entries for a step's ``info`` (float32, :func:`n_privileged`).

    Args:
        info: The env's step or reset ``info``.
        last_height_mm: True height at the previous step, mm (None at reset: rate 0).
        period_s: Control period, s.
    """
    h = float(info["true_height_mm"])
    rate = 0.0 if last_height_mm is None else (h - last_height_mm) / period_s
    values = {
        "true_remaining_mm": float(info["target_height_mm"]) - h,
        "true_rate_mm_s": rate,
        "in_flight_ml": float(info["in_flight_ml"]),
        "bottle_ml": float(info["bottle_ml"]),
    }
    out = [values[name] / scale for name, scale in PRIVILEGED]
    for key, names in _onehots():
        out += [float(info[key] == n) for n in names]
    return np.asarray(out, np.float32)
