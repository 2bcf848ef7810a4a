"""Shared, cached physics runs for the tests: each scripted pour is simulated once per session."""

from __future__ import annotations

import functools

import numpy as np

from pour_gym.commands.pours import tilt_hold_back
from pour_gym.sim.world import PourWorld


@functools.cache
def scripted_pour(
    liquid: str,
    bottle: str,
    volume_ml: float,
    angle_deg: float,
    hold_s: float,
    settle_s: float = 2.5,
    cup: str = "blue",
):
    """Records of a tilt-hold-back pour (see :func:`pour_gym.commands.pours.tilt_hold_back`)."""
    world = PourWorld(liquid, bottle, cup)
    world.reset(volume_ml)
    recs = tilt_hold_back(world, np.radians(angle_deg), hold_s, settle_s=settle_s)
    final = world.liquid.positions(), world.liquid.regions()
    world.close()
    return recs, final


@functools.cache
def onset_angle(volume_ml: float, bottle: str = "small_opening") -> float:
    """Wrist angle (deg) at which liquid first leaves the bottle under a slow 0.15 rad/s tilt."""
    world = PourWorld("water", bottle, "blue")
    world.reset(volume_ml)
    while world.wrist_angle < np.radians(55):
        world.step(1.0)
    try:
        while world.wrist_angle < np.radians(120):
            world.step(0.15)
            if world.volumes().bottle_ml < volume_ml - 1.0:
                return float(np.degrees(world.wrist_angle))
        return float("nan")
    finally:
        world.close()


def after_flow(recs):
    """From the step where the bottle stops losing liquid (the outflow has ended, the wrist is
    on its way back): (that step, liquid in flight then, cup volumes)."""
    bottle = np.array([r.volumes.bottle_ml for r in recs])
    back = [r.phase for r in recs].index("back")
    stop = next(i for i in range(back, len(recs) - 1) if bottle[i + 1] >= bottle[i] - 1e-9)
    cup = np.array([r.volumes.cup_ml for r in recs])
    return stop, recs[stop].volumes.flight_ml, cup


@functools.cache
def ramp_interval(liquid: str, liquid_model: str = "particles", per_substep: bool = False) -> float:
    """Control steps (of the default 10 Hz) from the first ml to 40 ml in the cup under a
    constant 0.2 rad/s tilt from upright, 500 ml in the small bottle over the blue cup (the
    fidelity issue's measure of viscosity where the flow is thin).

    The crossings are interpolated linearly between the readings (the cup's volume after each
    control step); ``per_substep`` runs the world at one substep per control step (240 Hz)
    and so reads the cup every substep.
    """
    from pour_gym.sim.world import WorldConfig

    cfg = WorldConfig(liquid_model=liquid_model)
    if per_substep:
        cfg = WorldConfig(liquid_model=liquid_model, control_hz=1.0 / cfg.pbf.substep)
    per = cfg.substeps / WorldConfig().substeps  # control steps of 10 Hz per reading
    world = PourWorld(liquid, "small_opening", "blue", cfg)
    world.reset(500.0)
    cup = [0.0]
    while cup[-1] < 40.0 and len(cup) * per < 400:
        world.step(0.2)
        cup.append(world.volumes().cup_ml)
    world.close()
    v = np.array(cup)
    assert v[-1] >= 40.0, f"{liquid}: only {v[-1]:.1f} ml in the cup"

    def crossing(ml):
        k = int(np.argmax(v >= ml))
        return k - 1 + (ml - v[k - 1]) / (v[k] - v[k - 1])

    return float(crossing(40.0) - crossing(1.0)) * per
