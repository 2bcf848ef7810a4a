"""The catalogs of the paper: its cups and bottles as radius profiles, and its liquids.

Containers. The paper gives the bottom diameters of the cups (blue 7.5 cm, text 5 cm, patterned
6 cm and "the widest cup of the three": here the widest from 15 mm up) and the openings of the
bottles (small 2.5 cm, wide 4.5 cm).
Everything else here is a choice, made once:

* cups are 10 cm deep inside, so a 70 mm target leaves 30 mm of margin below the rim;
* walls are 3 mm, cup bottoms 6 mm, bottle bottoms 4 mm;
* bottles are 20 cm tall inside and hold about 700-800 ml, so 500 ml leaves headroom and the
  pour onset angle depends on the volume, as with the paper's bottles;
* both bottles share height and body radius, so the same grasp and wrist placement serve both.

Liquids. Sources of the figures (all near 20 degC):

* water: density 998 kg/m^3, viscosity 1.0 mPa s (CRC Handbook of Chemistry and Physics);
  refractive index 1.333 at 589 nm, 1.328 at the 830 nm of the structured-light projector
  (Hale & Querry 1973, Appl. Opt. 12:555).
* carbonated water: as water; dissolved CO2 changes density and index by well under 1 %.
* olive oil: density ~911 kg/m^3, viscosity ~84 mPa s (Sahasrabudhe et al. 2017, Int. J. Food
  Prop. 20:1965), refractive index ~1.467 (Codex standard for olive oils, 1.4677-1.4705 at 20 degC).
* milk: opaque, density ~1030 kg/m^3, ~2 mPa s (Walstra et al., Dairy Science and Technology).
* orange juice: opaque, density ~1045 kg/m^3, a few mPa s for pulp-free juice (Falguera &
  Ibarz, Juice Processing, 2014).

The refractive index of an opaque liquid does not matter to the sensor (it sees the surface);
it is kept for completeness.
"""

from __future__ import annotations

from dataclasses import dataclass

from pour_gym.world.geometry import Container

CUPS: dict[str, Container] = {
    "blue": Container(
        "blue",
        profile_z=(0.0, 0.100),
        profile_r=(0.0375, 0.0410),
        empty_mass=0.25,
        color=(0.15, 0.30, 0.75, 1.0),
    ),
    "text": Container(
        "text",
        profile_z=(0.0, 0.100),
        profile_r=(0.0250, 0.0300),
        empty_mass=0.2,
        color=(0.92, 0.92, 0.88, 1.0),
    ),
    "patterned": Container(
        "patterned",
        # A 6 cm floor flaring within its first 15 mm into a bowl: the widest cup at every
        # height the grid fills (20-70 mm) and at the rim, as the paper calls it "the widest".
        profile_z=(0.0, 0.015, 0.100),
        profile_r=(0.0300, 0.0400, 0.0480),
        empty_mass=0.25,
        color=(0.85, 0.55, 0.35, 1.0),
    ),
}

BOTTLES: dict[str, Container] = {
    "small_opening": Container(
        "small_opening",
        profile_z=(0.0, 0.140, 0.165, 0.200),
        profile_r=(0.0370, 0.0370, 0.0125, 0.0125),
        wall_thickness=0.0025,
        bottom_thickness=0.004,
        empty_mass=0.08,
        color=(0.25, 0.45, 0.95, 0.6),
    ),
    "wide_opening": Container(
        "wide_opening",
        profile_z=(0.0, 0.150, 0.170, 0.200),
        profile_r=(0.0370, 0.0370, 0.0225, 0.0225),
        wall_thickness=0.0025,
        bottom_thickness=0.004,
        empty_mass=0.12,
        color=(0.75, 0.75, 0.78, 1.0),
    ),
}


def _lookup(kind: str, catalog: dict[str, Container], value: str | Container) -> Container:
    if isinstance(value, Container):
        return value
    try:
        return catalog[value]
    except (KeyError, TypeError):
        valid = ", ".join(sorted(catalog))
        raise ValueError(f"unknown {kind} {value!r}; valid: {valid} (or a Container)") from None


def get_cup(cup: str | Container) -> Container:
    """A cup by catalog name, or a user's :class:`Container` passed through."""
    return _lookup("cup", CUPS, cup)


def cup_with_depth(cup: str | Container, depth_mm: float) -> Container:
    """A catalog cup made ``depth_mm`` deep inside (same name, floor and wall slope: the profile
    cut, or its last piece continued, at the new depth), for sensitivity runs of a depth the
    paper does not give.

    Raises:
        ValueError: on a depth outside (0, 300] mm.
    """
    import dataclasses

    import numpy as np

    base = get_cup(cup)
    depth = float(depth_mm) * 1e-3
    if not 0 < depth <= 0.3:
        raise ValueError(f"cup depth must be in (0, 300] mm, got {depth_mm}")
    z, r = np.asarray(base.profile_z, float), np.asarray(base.profile_r, float)
    slope = (r[-1] - r[-2]) / (z[-1] - z[-2])
    r_end = (
        float(np.interp(depth, z, r)) if depth <= z[-1] else float(r[-1] + slope * (depth - z[-1]))
    )
    keep = z < depth - 1e-9
    return dataclasses.replace(
        base, profile_z=(*map(float, z[keep]), depth), profile_r=(*map(float, r[keep]), r_end)
    )


def get_bottle(bottle: str | Container) -> Container:
    """A bottle by catalog name, or a user's :class:`Container` passed through."""
    return _lookup("bottle", BOTTLES, bottle)


@dataclass(frozen=True)
class Liquid:
    """A liquid's physical and optical properties.

    Attributes:
        name: Catalog name.
        density: Mass density, kg/m^3.
        viscosity: Dynamic viscosity, Pa s (water: 1.0e-3).
        refractive_index: Index of refraction at the projector's near-infrared wavelength.
        transparent: True when the depth camera sees through the liquid to the bottom.
        color: RGB colour for rendering, each in [0, 1].
        bubbles: Whether the liquid carries gas bubbles (carbonated); informational.
    """

    name: str
    density: float
    viscosity: float
    refractive_index: float
    transparent: bool
    color: tuple[float, float, float] = (0.6, 0.8, 1.0)
    bubbles: bool = False

    def __post_init__(self) -> None:
        if not self.density > 0:
            raise ValueError(f"liquid {self.name!r}: density must be > 0 kg/m^3")
        if not self.viscosity > 0:
            raise ValueError(f"liquid {self.name!r}: viscosity must be > 0 Pa s")
        if not self.refractive_index >= 1.0:
            raise ValueError(f"liquid {self.name!r}: refractive_index must be >= 1")


LIQUIDS: dict[str, Liquid] = {
    "water": Liquid("water", 998.0, 1.0e-3, 1.328, True, (0.55, 0.75, 0.95)),
    "carbonated_water": Liquid(
        "carbonated_water", 1000.0, 1.0e-3, 1.328, True, (0.6, 0.8, 0.95), bubbles=True
    ),
    "olive_oil": Liquid("olive_oil", 911.0, 84.0e-3, 1.467, True, (0.75, 0.7, 0.2)),
    "milk": Liquid("milk", 1030.0, 2.0e-3, 1.35, False, (0.97, 0.97, 0.95)),
    "orange_juice": Liquid("orange_juice", 1045.0, 3.0e-3, 1.35, False, (1.0, 0.6, 0.1)),
}


def get_liquid(liquid: str | Liquid) -> Liquid:
    """A liquid by catalog name, or a user's :class:`Liquid` passed through."""
    if isinstance(liquid, Liquid):
        return liquid
    try:
        return LIQUIDS[liquid]
    except (KeyError, TypeError):
        valid = ", ".join(sorted(LIQUIDS))
        raise ValueError(f"unknown liquid {liquid!r}; valid: {valid} (or a Liquid)") from None
