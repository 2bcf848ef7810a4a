"""The cups and bottles of the paper, as radius profiles.

The paper gives the bottom diameters of the cups (blue 7.5 cm, text 5 cm, patterned 6 cm and the
widest at the top) and the openings of the bottles (small 2.5 cm, wide 4.5 cm). Everything else
here is a choice, made once:

* cups are 10 cm deep inside, so a 70 mm target leaves 30 mm of margin below the rim;
* walls are 3 mm, cup bottoms 6 mm, bottle bottoms 4 mm;
* bottles are 20 cm tall inside and hold about 700-800 ml, so 500 ml leaves headroom and the
  pour onset angle depends on the volume, as with the paper's bottles;
* both bottles share height and body radius, so the same grasp and wrist placement serve both.
"""

from __future__ import annotations

from pour_gym.geometry import Container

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
        profile_z=(0.0, 0.050, 0.100),
        profile_r=(0.0300, 0.0380, 0.0480),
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


def get_bottle(bottle: str | Container) -> Container:
    """A bottle by catalog name, or a user's :class:`Container` passed through."""
    return _lookup("bottle", BOTTLES, bottle)
