"""The simulation: the PyBullet scene and the liquid, advanced together.

:class:`PourWorld` is what the environment, the benchmark and the tests drive: a wrist velocity
command per control step in, bottle pose, region volumes and ground-truth cup height out.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pour_gym.liquid.base import LiquidModel, RegionVolumes
from pour_gym.liquid.flow import FlowConfig, FlowLiquid
from pour_gym.liquid.particles import ParticleLiquid, PBFConfig
from pour_gym.task import check_fill
from pour_gym.world.catalog import Liquid, get_bottle, get_cup, get_liquid
from pour_gym.world.geometry import Container
from pour_gym.world.scene import Scene, WristConfig
from pour_gym.world.transforms import Pose, Poses

LIQUID_MODELS = ("particles", "flow")


@dataclass(frozen=True)
class WorldConfig:
    """Timing of the world.

    Attributes:
        control_hz: Control steps per second, Hz.
        pbf: Particle liquid parameters (its substep is also PyBullet's time step, for both
            liquid models).
        wrist: Wrist joint parameters.
        liquid_model: ``"particles"`` (Position Based Fluids, :mod:`pour_gym.liquid`) or
            ``"flow"`` (reduced-order, :mod:`pour_gym.liquid.flow`, a few hundred times faster).
        flow: Constants of the reduced-order liquid (default: fitted, ``flow.yml``).
    """

    control_hz: float = 10.0
    pbf: PBFConfig = field(default_factory=PBFConfig)
    wrist: WristConfig = field(default_factory=WristConfig)
    liquid_model: str = "particles"
    flow: FlowConfig | None = None

    def __post_init__(self) -> None:
        if self.liquid_model not in LIQUID_MODELS:
            raise ValueError(
                f"unknown liquid_model {self.liquid_model!r}; valid: {', '.join(LIQUID_MODELS)}"
            )
        if not 0 < self.control_hz <= 1.0 / self.pbf.substep:
            raise ValueError(
                f"control_hz must be in (0, {1.0 / self.pbf.substep:.0f}] Hz, got {self.control_hz}"
            )

    @property
    def substeps(self) -> int:
        """Physics substeps per control step."""
        return max(1, int(round(1.0 / (self.control_hz * self.pbf.substep))))

    @property
    def control_dt(self) -> float:
        """Duration of one control step, s (a whole number of substeps)."""
        return self.substeps * self.pbf.substep


class PourWorld:
    """A bottle on a wrist over a cup, with a particle or a reduced-order liquid.

    Args:
        liquid, bottle, cup: Catalog names or objects.
        config: Timing and numerics.
    """

    def __init__(
        self,
        liquid: str | Liquid = "water",
        bottle: str | Container = "small_opening",
        cup: str | Container = "blue",
        config: WorldConfig | None = None,
    ) -> None:
        self.config = config or WorldConfig()
        self.liquid_props = get_liquid(liquid)
        self.bottle = get_bottle(bottle)
        self.cup = get_cup(cup)
        self.scene = Scene(self.bottle, self.cup, self.config.wrist, self.config.pbf.substep)
        cup_pose = self.scene.cup_pose
        self.liquid: LiquidModel
        if self.config.liquid_model == "flow":
            self.liquid = FlowLiquid(
                self.liquid_props, self.bottle, self.cup, cup_pose, self.config.flow
            )
        else:
            self.liquid = ParticleLiquid(
                self.liquid_props, self.bottle, self.cup, cup_pose, self.config.pbf
            )
        self.time = 0.0

    @property
    def control_dt(self) -> float:
        """Duration of one control step, s."""
        return self.config.control_dt

    def reset(self, initial_volume_ml: float, initial_cup_height_mm: float = 0.0) -> None:
        """Bottle upright holding ``initial_volume_ml``; cup pre-filled to the given height.

        Raises:
            ValueError: on a volume outside [0, bottle capacity] or a pre-fill outside
                [0, cup inner height) (:func:`pour_gym.task.check_fill`).
        """
        vol, pre = check_fill(self.bottle, self.cup, initial_volume_ml, initial_cup_height_mm)
        pose = self.scene.reset(0.0)
        self.liquid.reset(pose, vol, pre)
        self.scene.set_payload(self.liquid.bottle_liquid_mass())
        self.time = 0.0

    def tilt_to(self, angle: float, max_steps: int = 100) -> None:
        """Drive the wrist from where it is to ``angle`` (rad) and to rest, the liquid moving
        along (a start tilted for a training curriculum), then count time from 0 again.

        A proportional command (3 rad/s per rad, within the wrist's speed) for at most
        ``max_steps`` control steps, until the angle is within 1 mrad and the wrist at rest.
        """
        for _ in range(max_steps):
            err = angle - self.wrist_angle
            if abs(err) < 1e-3 and abs(self.wrist_velocity) < 1e-3:
                break
            self.step(float(np.clip(3.0 * err, -1.0, 1.0)))
        self.time = 0.0

    def step(self, wrist_velocity: float) -> Poses:
        """Advance one control step with a commanded wrist velocity, rad/s.

        Returns:
            The bottle's pose at the end of each substep (what the liquid was advanced with).
        """
        cfg = self.config
        poses = self.scene.step(wrist_velocity, cfg.substeps)
        self.liquid.advance(poses, cfg.pbf.substep)
        self.scene.set_payload(self.liquid.bottle_liquid_mass())
        self.time += self.control_dt
        return poses

    # ------------------------------------------------------------------ queries
    def volumes(self) -> RegionVolumes:
        return self.liquid.volumes()

    def true_height_mm(self) -> float:
        """Ground-truth liquid height in the cup, mm (cup volume through the height function)."""
        return self.liquid.true_cup_height_mm()

    def bottle_pose(self) -> Pose:
        return self.scene.bottle_pose()

    @property
    def wrist_angle(self) -> float:
        return self.scene.wrist_angle()

    @property
    def wrist_velocity(self) -> float:
        return self.scene.wrist_velocity()

    def close(self) -> None:
        self.scene.close()
