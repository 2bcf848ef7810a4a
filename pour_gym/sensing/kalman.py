"""Kalman filter on the liquid height (Do & Burgard, Sec. 3.2), with filterpy.

State x = [h, h_dot] (mm, mm/s), constant velocity: F = [[1, dt], [0, 1]],
Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]] (``Q_continuous_white_noise``), measurement z = h (mm)
with variance R (mm^2). R and q are fitted from recorded simulated pours by
``pour-gym fit-kalman`` (see :mod:`pour_gym.commands.fit_kalman`), separately for transparent
and opaque liquids, and stored in ``pour_gym/data/kalman.yml``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources

import numpy as np
import yaml
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter

KALMAN_FILE = "kalman.yml"


@dataclass(frozen=True)
class KalmanParams:
    """Noise parameters of the height filter.

    Attributes:
        r: Measurement variance, mm^2.
        q: Spectral density of the white-noise acceleration, mm^2/s^3.
    """

    r: float
    q: float


@functools.cache
def load_params(transparent: bool) -> KalmanParams:
    """The fitted parameters for a transparent or an opaque liquid (read once per process)."""
    text = resources.files("pour_gym.data").joinpath(KALMAN_FILE).read_text()
    data = yaml.safe_load(text)
    entry = data["transparent" if transparent else "opaque"]
    return KalmanParams(r=float(entry["r_mm2"]), q=float(entry["q_mm2_per_s3"]))


class HeightFilter:
    """Constant-velocity Kalman filter of the liquid height.

    Args:
        params: R and q.
        dt: Time between predictions, s.
    """

    def __init__(self, params: KalmanParams, dt: float) -> None:
        self.params = params
        self.dt = float(dt)
        kf = KalmanFilter(dim_x=2, dim_z=1)
        kf.F = np.array([[1.0, self.dt], [0.0, 1.0]])
        kf.H = np.array([[1.0, 0.0]])
        kf.Q = Q_continuous_white_noise(dim=2, dt=self.dt, spectral_density=params.q)
        kf.R = np.array([[params.r]])
        self.kf = kf
        self.reset()

    def reset(self, height_mm: float = 0.0) -> None:
        """Start at ``height_mm`` (mm), rate 0, with the uncertainty of one measurement."""
        self.kf.x = np.array([[float(height_mm)], [0.0]])
        # The first measurement may come mid-pour: rate unknown up to ~20 mm/s.
        self.kf.P = np.diag([self.params.r, 400.0])
        self.initialized = False
        self._first: float | None = None  # the first measurement, mm
        self._since = 0  # predictions since it

    def step(self, measurement_mm: float | None) -> tuple[float, float]:
        """Predict one ``dt`` and fuse a measurement if there is one.

        The filter starts from its first two readings (two-point differencing): the first sets
        the height, the second the height and the rate, their difference over the time between
        them, with the covariance of that estimate (R and 2R / T^2 for a gap of T s). The
        liquid is often first seen mid-pour, already rising. Returns (height mm, rate mm/s).
        """
        if not self.initialized:
            if self._first is not None:
                self._since += 1
            if measurement_mm is None:
                if self._first is not None:
                    self.kf.predict()
                return self.height, self.rate
            z = float(measurement_mm)
            if self._first is None:
                self._first = z
                self.kf.x = np.array([[z], [0.0]])
                self.kf.P = np.diag([self.params.r, 400.0])
                return self.height, self.rate
            t = self._since * self.dt
            r = self.params.r
            self.kf.x = np.array([[z], [(z - self._first) / t]])
            self.kf.P = np.array([[r, r / t], [r / t, 2.0 * r / (t * t)]])
            self.initialized = True
            return self.height, self.rate
        self.kf.predict()
        if measurement_mm is not None:
            self.kf.update(np.array([[float(measurement_mm)]]))
        return self.height, self.rate

    @property
    def height(self) -> float:
        return float(self.kf.x[0, 0])

    @property
    def rate(self) -> float:
        return float(self.kf.x[1, 0])
