"""``pour-gym bench``: speed of the physics (and, as they exist, the sensing and the env)."""

from __future__ import annotations

import time

import numpy as np

from pour_gym.liquid import _SETTLED
from pour_gym.pours import tilt_hold_back
from pour_gym.world import PourWorld


def bench_physics(volume_ml: float = 400.0, angle_deg: float = 100.0, hold_s: float = 2.5) -> dict:
    """A scripted pour of water from the small bottle into the blue cup, timed.

    Tilts to ``angle_deg`` (past the ~82 deg onset of 400 ml), holds, tilts back and settles.

    Returns:
        A dict of the figures printed by ``pour-gym bench``.
    """
    world = PourWorld("water", "small_opening", "blue")
    _SETTLED.clear()
    t0 = time.perf_counter()
    world.reset(volume_ml)
    reset_cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    world.reset(volume_ml)
    reset_warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    recs = tilt_hold_back(world, np.radians(angle_deg), hold_s)
    wall = time.perf_counter() - t0
    n_steps = len(recs)
    sim = recs[-1].t
    substeps = n_steps * world.config.substeps
    n = world.liquid.n
    v = recs[-1].volumes
    world.close()
    return {
        "particles": n,
        "control_steps": n_steps,
        "substeps_per_control_step": world.config.substeps,
        "us_per_particle_substep": wall / (substeps * n) * 1e6,
        "ms_per_control_step": wall / n_steps * 1e3,
        "control_steps_per_s": n_steps / wall,
        "realtime_factor": sim / wall,
        "reset_cold_s": reset_cold,
        "reset_cached_s": reset_warm,
        "poured_ml": v.cup_ml,
        "spilled_ml": v.spilled_ml,
    }


def print_physics(r: dict) -> None:
    print("physics: 400 ml water, small_opening bottle -> blue cup, tilt 100 deg, hold, back")
    print(f"  particles                   {r['particles']}")
    print(f"  control steps (10 Hz)       {r['control_steps']}  "
          f"({r['substeps_per_control_step']} substeps each)")  # fmt: skip
    print(f"  us per particle-substep     {r['us_per_particle_substep']:.2f}")
    print(f"  wall ms per control step    {r['ms_per_control_step']:.1f}")
    print(f"  control steps/s             {r['control_steps_per_s']:.2f}")
    print(f"  realtime factor             {r['realtime_factor']:.2f}")
    print(f"  reset (settle) s            {r['reset_cold_s']:.2f} cold, "
          f"{r['reset_cached_s'] * 1e3:.1f} ms cached")  # fmt: skip
    print(f"  poured / spilled ml         {r['poured_ml']:.1f} / {r['spilled_ml']:.1f}")
