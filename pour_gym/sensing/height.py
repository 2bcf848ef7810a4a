"""The height observation: camera -> perception -> Kalman filter, as one step per control step."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from pour_gym.sensing.camera import CameraConfig, DepthFrame, RGBDSensor, Window
from pour_gym.sensing.kalman import HeightFilter, KalmanParams, load_params
from pour_gym.sensing.perception import (
    CupNotFound,
    LiquidHeightEstimator,
    Measurement,
    PerceptionConfig,
)
from pour_gym.sim.world import PourWorld

#: Pixels around the liquid region that the per-step capture includes (see
#: ``HeightSensing._measure_window``).
_WINDOW_MARGIN_PX = 9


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
    """Camera, pipeline and filter over a :class:`~pour_gym.sim.world.PourWorld`.

    Args:
        world: The physical world.
        camera: Camera parameters.
        perception: Pipeline parameters.
        kalman: Filter parameters (default: the fitted ones for the liquid's optical class).
        dropout: Probability that a control step's frame yields no measurement (the filter then
            predicts only). The detection of the cup at reset is not subject to it.
        latency_steps: Control steps between a frame's capture and its reading reaching the
            agent (camera, point cloud processing, filter; 0 = none).
        detect_tries: Full frames (fresh noise each) tried at reset before giving up on the
            cup, as a robot would look again.
        latency_jitter: Probability per control step that the reading reaching the agent is one
            step older than ``latency_steps`` (a frame late: the agent sees the previous
            reading again, or skips one); 0 = none.
    """

    def __init__(
        self,
        world: PourWorld,
        camera: CameraConfig | None = None,
        perception: PerceptionConfig | None = None,
        kalman: KalmanParams | None = None,
        dropout: float = 0.0,
        latency_steps: int = 0,
        detect_tries: int = 5,
        latency_jitter: float = 0.0,
    ) -> None:
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {dropout}")
        if not 0.0 <= latency_jitter < 1.0:
            raise ValueError(f"latency_jitter must be in [0, 1), got {latency_jitter}")
        if latency_steps < 0 or detect_tries < 1:
            raise ValueError("latency_steps must be >= 0 and detect_tries >= 1")
        self.world = world
        liq = world.liquid_props
        self.sensor = RGBDSensor(world.scene, liq, camera)
        self.estimator = LiquidHeightEstimator(
            liq.refractive_index, liq.transparent, world.cup.floor_z, perception
        )
        self.filter = HeightFilter(kalman or load_params(liq.transparent), world.control_dt)
        self.dropout = float(dropout)
        self.latency_steps = int(latency_steps)
        self.latency_jitter = float(latency_jitter)
        self.detect_tries = int(detect_tries)
        self.last_frame: DepthFrame | None = None
        self.cup_found = False
        self.age_s = 0.0
        # The readings a lag can reach (the jitter's one step more included).
        self._pending: deque[HeightReading] = deque(maxlen=self.latency_steps + 2)
        #: Capture the whole crop every step (the depth observation, recordings); otherwise
        #: only the part the measurement reads (:meth:`_measure_window`).
        self.whole_crop = False
        self._window: Window = self.sensor.crop

    def reset(self, rng: np.random.Generator) -> HeightReading:
        """Find the cup in a full frame (looking again up to ``detect_tries`` times) and start
        the filter; returns the first reading.

        If the cup is not found, :attr:`cup_found` is False and every reading of the episode
        says "no measurement".
        """
        self.filter.reset(0.0)
        self.age_s = 0.0
        self._pending.clear()
        self.cup_found = False
        for _ in range(self.detect_tries):
            frame = self.sensor.capture(self.world.liquid.view(), rng, full=True)
            try:
                self.estimator.find_cup(frame, rng)
            except CupNotFound:
                continue
            self.cup_found = True
            break
        else:
            self.estimator.cup = None
        self._window = self._measure_window()
        # The first height from the crop around the cup of this full frame (the pipeline's
        # region lies inside it), as every later frame is measured.
        return self._read(self.estimator.measure(frame.window_of(self.sensor.crop)), frame, rng)

    def step(self, rng: np.random.Generator) -> HeightReading:
        """Capture the crop around the cup, measure, filter; returns the reading that reaches
        the agent now (the one captured ``latency_steps`` steps ago)."""
        win = self.sensor.crop if self.whole_crop else self._window
        frame = self.sensor.capture(self.world.liquid.view(), rng, window=win)
        m = self.estimator.measure(frame)
        if self.dropout and rng.random() < self.dropout:
            m = Measurement(None, None, m.alpha_rad, 0)
        return self._read(m, frame, rng)

    def _measure_window(self) -> Window:
        """The part of the crop the measurement reads: the liquid region's pixels, with the
        margin the capture reaches from a pixel (the correlation window's half, 4 px, then the
        device model's lateral noise 1 px and depth-edge test 1 px; 3 px more against
        rounding). The whole crop when no cup was found."""
        crop = self.sensor.crop
        if self.estimator.cup is None:
            return crop
        cfg = self.sensor.config
        u_lo, v_lo, u_hi, v_hi = self.estimator.region_bounds(cfg.focal_px, cfg.cx, cfg.cy)
        m = _WINDOW_MARGIN_PX
        u0 = min(max(crop.u0, int(np.floor(u_lo)) - m), crop.u0 + crop.width - 1)
        v0 = min(max(crop.v0, int(np.floor(v_lo)) - m), crop.v0 + crop.height - 1)
        u1 = max(min(crop.u0 + crop.width, int(np.ceil(u_hi)) + m + 1), u0 + 1)
        v1 = max(min(crop.v0 + crop.height, int(np.ceil(v_hi)) + m + 1), v0 + 1)
        return Window(u0, v0, u1 - u0, v1 - v0)

    def _read(self, m: Measurement, frame: DepthFrame, rng: np.random.Generator) -> HeightReading:
        self.last_frame = frame
        h, rate = self.filter.step(m.height_mm)
        if m.detected:
            self.age_s = 0.0
        else:
            self.age_s += self.world.control_dt
        self._pending.append(HeightReading(m.raw_mm, m.height_mm, h, rate, m.detected, self.age_s))
        lag = self.latency_steps
        # The draw only under jitter, so that a run without it draws what it always drew.
        if self.latency_jitter and rng.random() < self.latency_jitter:
            lag += 1
        if len(self._pending) > lag:
            r = self._pending[-1 - lag]
        else:
            # Nothing has arrived yet: no measurement, nothing estimated.
            r = HeightReading(None, None, 0.0, 0.0, False, 0.0)
        # The age the agent sees counts from the capture of the last valid frame.
        return HeightReading(
            r.raw_mm,
            r.measured_mm,
            r.estimated_mm,
            r.rate_mm_s,
            r.valid,
            r.age_s + lag * self.world.control_dt,
        )
