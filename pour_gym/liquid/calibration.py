"""Calibration of the particle liquid's surface: ``python -m pour_gym.liquid.calibration``.

A cylinder that is no cup of the catalog (radius 40 mm, 100 mm deep) is filled to a few
heights and settled; the reconstructed surface's mean height over the cylinder's inner part,
minus the fill's height, is fitted as ``a + b h``: the constant is the surface's offset above
its top particles (``PBFConfig.surface_offset``), the slope the compression of the settled
liquid (``PBFConfig.rest_volume``). The printed constants are those to set as
:class:`~pour_gym.liquid.particles.PBFConfig`'s defaults.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from pour_gym.liquid.particles import ParticleLiquid, PBFConfig
from pour_gym.world.catalog import get_bottle, get_liquid
from pour_gym.world.geometry import Container
from pour_gym.world.transforms import Pose

#: The calibration container, and the fills, mm.
CYLINDER = Container("calibration cylinder", (0.0, 0.100), (0.040, 0.040))
FILLS_MM = (15.0, 30.0, 45.0, 60.0, 75.0)
_ASIDE = Pose(np.array([0.0, 0.3, 0.08]), np.eye(3))


def surface_error_mm(config: PBFConfig, fill_mm: float, settle_s: float = 1.5) -> float:
    """Mean reconstructed surface height minus the fill's height in the cylinder, mm (over
    the nodes more than two spacings from its wall)."""
    liq = ParticleLiquid(
        get_liquid("water"), get_bottle("small_opening"), CYLINDER, Pose.identity(), config
    )
    liq.reset(_ASIDE, 0.0, fill_mm)
    steps = int(round(settle_s / config.substep))
    liq.advance([_ASIDE] * steps, config.substep)
    field = liq.view().field
    g = np.arange(field.z.shape[0]) * field.cell
    gx, gy = np.meshgrid(field.x0 + g, field.y0 + g)
    core = np.hypot(gx, gy) < CYLINDER.bottom_radius - 2 * config.spacing
    height = liq.cup.height_mm(liq.volumes().cup_ml)
    return float(np.mean(field.z[core] - field.floor_z) * 1e3 - height)


def calibrate(base: PBFConfig | None = None) -> tuple[float, float, list[float]]:
    """(rest_volume, surface_offset) that cancel the fitted error, and the errors measured
    with the base constants (mm per fill)."""
    base = replace(base or PBFConfig(), settle_time=0.0)
    errs = [surface_error_mm(base, h) for h in FILLS_MM]
    b, a = np.polyfit(np.asarray(FILLS_MM), errs, 1)
    # Heights scale with 1 / rest_volume: h / k' = h (1 - b) cancels the slope b.
    rest_volume = base.rest_volume * (1.0 + b)
    offset = base.surface_offset - a / (base.spacing * 1e3)
    return float(rest_volume), float(offset), errs


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    base = PBFConfig()
    k, off, errs = calibrate(base)
    print("errors with the current constants, mm:", [round(e, 3) for e in errs])
    print(f"rest_volume: {k:.4f}  surface_offset: {off:.4f}")
    after = calibrate(replace(base, rest_volume=k, surface_offset=off))[2]
    print("errors with these, mm:", [round(e, 3) for e in after])


if __name__ == "__main__":
    main()
