"""The scripted open-loop pour (tilt, hold, back, settle), shared by the benchmark, the fits
and the tests."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pour_gym.liquid.base import RegionVolumes
from pour_gym.sim.world import PourWorld
from pour_gym.world.transforms import Pose


@dataclass(frozen=True)
class PourRecord:
    """One control step of a scripted pour.

    Attributes:
        t: Simulated time at the end of the step, s.
        phase: "tilt", "hold", "back" or "settle".
        angle: Wrist angle, rad.
        volumes: Region volumes, ml.
        poses: The bottle's pose at the end of each substep of the step.
    """

    t: float
    phase: str
    angle: float
    volumes: RegionVolumes
    poses: tuple[Pose, ...] = ()


def servo_velocity(world: PourWorld, target_angle: float, gain: float = 4.0) -> float:
    """Wrist speed command (rad/s) that drives the wrist to ``target_angle`` (rad)."""
    w = world.config.wrist
    return float(np.clip(gain * (target_angle - world.wrist_angle), -w.max_speed, w.max_speed))


def tilt_hold_back(
    world: PourWorld,
    angle: float,
    hold_s: float,
    settle_s: float = 1.0,
    on_step: Callable[[PourRecord], None] | None = None,
    tilt_speed: float | None = None,
) -> list[PourRecord]:
    """Tilt to ``angle`` rad, hold for ``hold_s`` s, rotate back upright, wait ``settle_s`` s.

    Args:
        world: A reset world.
        angle: Hold angle, rad.
        hold_s: Time held at the angle, s (counted from reaching it within 1 deg).
        settle_s: Time waited upright at the end, s.
        on_step: Called with each step's record.
        tilt_speed: Largest tilting speed, rad/s (default: the wrist's maximum).
    """
    records: list[PourRecord] = []
    speed = tilt_speed if tilt_speed is not None else world.config.wrist.max_speed
    dt = world.control_dt

    def step(phase: str, velocity: float) -> None:
        poses = world.step(velocity)
        r = PourRecord(world.time, phase, world.wrist_angle, world.volumes(), tuple(poses))
        records.append(r)
        if on_step is not None:
            on_step(r)

    while abs(world.wrist_angle - angle) > np.radians(1.0) and world.time < 30.0:
        step("tilt", float(np.clip(servo_velocity(world, angle), -speed, speed)))
    for _ in range(int(round(hold_s / dt))):
        step("hold", servo_velocity(world, angle))
    while world.wrist_angle > np.radians(1.0) and world.time < 60.0:
        step("back", servo_velocity(world, 0.0))
    for _ in range(int(round(settle_s / dt))):
        step("settle", servo_velocity(world, 0.0))
    return records
