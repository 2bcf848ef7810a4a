"""The height observation: camera -> perception -> Kalman filter, as one step per control step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pour_gym.kalman import HeightFilter, KalmanParams, load_params
from pour_gym.perception import LiquidHeightEstimator, Measurement, PerceptionConfig
from pour_gym.sensor import CameraConfig, DepthFrame, RGBDSensor
from pour_gym.world import PourWorld


@dataclass(frozen=True)
class HeightReading:
    """The sensing result of one control step.

    Attributes:
        raw_mm: h_r of this frame, mm, or None when nothing was detected.
        measured_mm: After Eq. 1 (= raw for opaque liquids), mm, or None.
        estimated_mm: Kalman-filtered height, mm.
        rate_mm_s: Kalman-filtered rate, mm/s.
        valid: Whether this frame gave a measurement.
        age_s: Time since the last measurement, s (0 when this frame gave one).
    """

    raw_mm: float | None
    measured_mm: float | None
    estimated_mm: float
    rate_mm_s: float
    valid: bool
    age_s: float


class HeightSensing:
    """Camera, pipeline and filter over a :class:`~pour_gym.world.PourWorld`.

    Args:
        world: The physical world.
        camera: Camera parameters.
        perception: Pipeline parameters.
        kalman: Filter parameters (default: the fitted ones for the liquid's optical class).
    """

    def __init__(
        self,
        world: PourWorld,
        camera: CameraConfig | None = None,
        perception: PerceptionConfig | None = None,
        kalman: KalmanParams | None = None,
    ) -> None:
        self.world = world
        liq = world.liquid_props
        self.sensor = RGBDSensor(world.scene, liq, camera)
        self.estimator = LiquidHeightEstimator(
            liq.refractive_index, liq.transparent, world.cup.floor_z, perception
        )
        self.filter = HeightFilter(kalman or load_params(liq.transparent), world.control_dt)
        self.last_frame: DepthFrame | None = None
        self.age_s = 0.0

    def reset(self, rng: np.random.Generator) -> HeightReading:
        """Find the cup in a full frame and start the filter; returns the first reading."""
        frame = self.sensor.capture(self.world.liquid.view(), rng, full=True)
        self.estimator.find_cup(frame, rng)
        self.filter.reset(0.0)
        self.age_s = 0.0
        return self._read(self.estimator.measure(frame), frame)

    def step(self, rng: np.random.Generator) -> HeightReading:
        """Capture the crop around the cup, measure, filter."""
        frame = self.sensor.capture(self.world.liquid.view(), rng)
        return self._read(self.estimator.measure(frame), frame)

    def _read(self, m: Measurement, frame: DepthFrame) -> HeightReading:
        self.last_frame = frame
        h, rate = self.filter.step(m.height_mm)
        if m.detected:
            self.age_s = 0.0
        else:
            self.age_s += self.world.control_dt
        return HeightReading(m.raw_mm, m.height_mm, h, rate, m.detected, self.age_s)
