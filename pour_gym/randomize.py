"""Randomised physics and perception: the parameters ``Pour-v1(randomize=...)`` draws per episode.

Every parameter has a nominal value (the env without randomisation), a default range (what
``randomize=True`` draws from) and the range the physics allows (a range asked for outside it is
refused). Draws are uniform, one per parameter in the order of :data:`PARAMS`, from the env's
``np_random`` at reset, so the same seed gives the same draws. A parameter a liquid model does
not have (the flow model's discharge on the particle liquid) is refused when asked for and left
out of ``randomize=True``.

The held-out set (``pour_gym/data/physics_heldout.yml``, :func:`load_ranges("heldout")`) has
ranges wider than the defaults on every parameter: a policy trained with ``randomize=True`` is
evaluated on it with ``pour-gym evaluate --randomize heldout``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from pour_gym.sensing.camera import CameraConfig
from pour_gym.world.catalog import Liquid
from pour_gym.world.geometry import Container

HELDOUT_FILE = "physics_heldout.yml"
#: Names :func:`load_ranges` resolves besides a YAML file's path.
SETS = ("default", "heldout")
_BOTH = ("particles", "flow")


@dataclass(frozen=True)
class Param:
    """One randomised parameter.

    Attributes:
        name: Its key in ``randomize={...}`` and ``info["physics"]``.
        unit: Unit of its values ("" for a factor).
        nominal: Its value without randomisation (None: the env's own argument, e.g. a latency).
        default: (low, high) drawn by ``randomize=True``.
        limits: (low, high) the physics allows (inclusive).
        models: The liquid models that have it.
        doc: What it changes.
    """

    name: str
    unit: str
    nominal: float | None
    default: tuple[float, float]
    limits: tuple[float, float]
    models: tuple[str, ...]
    doc: str


PARAMS: tuple[Param, ...] = (
    # The liquid.
    Param(
        "discharge_scale",
        "",
        1.0,
        (0.9, 1.1),
        (0.5, 1.5),
        ("flow",),
        "factor on the flow model's discharge coefficient Cd (how fast the opening passes "
        "liquid at a given head)",
    ),
    Param(
        "viscosity_scale",
        "",
        1.0,
        (0.8, 1.25),
        (0.25, 4.0),
        _BOTH,
        "factor on the liquid's viscosity: the flow model's viscous factor (for liquids more "
        "viscous than water), the particles' kernel viscosity",
    ),
    Param(
        "wall_shear_scale",
        "",
        1.0,
        (0.8, 1.25),
        (0.25, 4.0),
        ("particles",),
        "factor on the particles' wall shear (PBFConfig.wall_shear_scale)",
    ),
    Param(
        "bottle_volume_scale",
        "",
        1.0,
        (0.97, 1.03),
        (0.8, 1.2),
        _BOTH,
        "the bottle's actual volume over the task's nominal initial_volume_ml",
    ),
    # The robot.
    Param(
        "sensing_latency_s",
        "s",
        None,
        (0.4, 0.8),
        (0.0, 2.0),
        _BOTH,
        "the episode's sensing latency (the env's sensing_latency_s)",
    ),
    Param(
        "actuation_latency_s",
        "s",
        None,
        (0.0, 0.2),
        (0.0, 2.0),
        _BOTH,
        "the episode's actuation latency (the env's actuation_latency_s)",
    ),
    Param(
        "latency_jitter",
        "",
        0.0,
        (0.0, 0.2),
        (0.0, 0.9),
        _BOTH,
        "probability per control step that the reading reaches the agent one step late",
    ),
    Param(
        "max_accel",
        "rad/s^2",
        5.0,
        (3.0, 8.0),
        (0.5, 50.0),
        _BOTH,
        "the wrist's acceleration limit (WristConfig.max_accel)",
    ),
    # The sensor.
    Param(
        "camera_pitch_deg",
        "deg",
        0.0,
        (-2.0, 2.0),
        (-10.0, 10.0),
        _BOTH,
        "rotation of the camera's optical axis about its horizontal image axis",
    ),
    Param(
        "camera_yaw_deg",
        "deg",
        0.0,
        (-2.0, 2.0),
        (-10.0, 10.0),
        _BOTH,
        "rotation of the camera's optical axis about its vertical image axis",
    ),
    Param(
        "camera_x_mm",
        "mm",
        0.0,
        (-5.0, 5.0),
        (-50.0, 50.0),
        _BOTH,
        "camera displacement along the world x axis",
    ),
    Param(
        "camera_y_mm",
        "mm",
        0.0,
        (-5.0, 5.0),
        (-50.0, 50.0),
        _BOTH,
        "camera displacement along the world y axis",
    ),
    Param(
        "camera_z_mm",
        "mm",
        0.0,
        (-5.0, 5.0),
        (-50.0, 50.0),
        _BOTH,
        "camera displacement along the world z axis (up)",
    ),
    Param(
        "depth_bias_mm",
        "mm",
        0.0,
        (-3.0, 3.0),
        (-20.0, 20.0),
        _BOTH,
        "the device's depth offset, added to every valid depth",
    ),
    Param(
        "depth_scale",
        "",
        1.0,
        (0.99, 1.01),
        (0.9, 1.1),
        _BOTH,
        "the device's depth scale error, multiplying every valid depth",
    ),
    Param(
        "noise_scale",
        "",
        1.0,
        (0.8, 1.5),
        (0.0, 5.0),
        _BOTH,
        "factor on the device's axial disparity noise",
    ),
    Param(
        "frame_dropout",
        "",
        None,
        (0.0, 0.1),
        (0.0, 0.9),
        _BOTH,
        "probability that a frame yields no measurement (the env's sensor_dropout)",
    ),
    # The cups (the paper gives their floor diameters only).
    Param(
        "cup_depth_scale",
        "",
        1.0,
        (0.9, 1.1),
        (0.8, 1.5),
        _BOTH,
        "factor on the cup's inner depth (the floor diameter kept)",
    ),
    Param(
        "cup_flare_scale",
        "",
        1.0,
        (0.5, 1.5),
        (0.0, 3.0),
        _BOTH,
        "factor on the cup's widening above its floor (the floor diameter kept)",
    ),
)
PARAM = {p.name: p for p in PARAMS}


def _valid(model: str) -> str:
    return ", ".join(p.name for p in PARAMS if model in p.models)


def parse(spec, liquid_model: str) -> dict[str, tuple[float, float]] | None:
    """The ranges a ``randomize`` argument asks for (None: no randomisation).

    Args:
        spec: False/None (off), True (every parameter of the liquid model over its default
            range), or a mapping ``{name: [low, high]}`` (the others stay nominal).
        liquid_model: ``"particles"`` or ``"flow"``.

    Raises:
        ValueError: on an unknown name, a name the liquid model does not have, a range that is
            not two numbers with low <= high, or one outside the physical limits.
    """
    if spec is None or spec is False:
        return None
    if spec is True:
        return {p.name: p.default for p in PARAMS if liquid_model in p.models}
    if not isinstance(spec, Mapping):
        raise ValueError(
            f"randomize must be False, True or a mapping {{name: [low, high]}}, got {spec!r}"
        )
    out = {}
    for name, rng in spec.items():
        p = PARAM.get(name)
        if p is None or liquid_model not in p.models:
            what = "unknown" if p is None else f"not a parameter of the {liquid_model} liquid:"
            raise ValueError(
                f"randomize: {what} {name!r}; valid for liquid_model={liquid_model!r}: "
                f"{_valid(liquid_model)}"
            )
        try:
            lo, hi = (float(x) for x in rng)
        except (TypeError, ValueError):
            raise ValueError(f"randomize[{name!r}] must be [low, high], got {rng!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise ValueError(f"randomize[{name!r}]: need finite low <= high, got [{lo}, {hi}]")
        if lo < p.limits[0] or hi > p.limits[1]:
            raise ValueError(
                f"randomize[{name!r}] = [{lo}, {hi}] is outside what the physics allows, "
                f"[{p.limits[0]}, {p.limits[1]}] {p.unit}".rstrip()
            )
        out[name] = (lo, hi)
    # The draws run in the order of PARAMS whatever the mapping's order.
    return {p.name: out[p.name] for p in PARAMS if p.name in out}


def load_ranges(name_or_path: str, liquid_model: str) -> dict[str, tuple[float, float]]:
    """The ranges of a named set (``default``: ``randomize=True``'s; ``heldout``: the packaged
    held-out set) or of a YAML file mapping names to ``[low, high]``.

    Raises:
        FileNotFoundError: if the path does not exist; ValueError: as :func:`parse`.
    """
    if name_or_path == "default":
        return parse(True, liquid_model)
    if name_or_path == "heldout":
        data = yaml.safe_load(resources.files("pour_gym.data").joinpath(HELDOUT_FILE).read_text())
        data = {k: v for k, v in data.items() if liquid_model in PARAM[k].models}
    else:
        path = Path(name_or_path)
        if not path.exists():
            raise FileNotFoundError(
                f"--randomize {name_or_path}: no such file; give one of {', '.join(SETS)} or a "
                "YAML file of {name: [low, high]}"
            )
        data = yaml.safe_load(path.read_text())
    return parse(data or {}, liquid_model)


def draw(ranges: Mapping[str, tuple[float, float]], rng: np.random.Generator) -> dict:
    """One value per parameter of ``ranges``, uniform in its range, in the order of ``ranges``."""
    return {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in ranges.items()}


def vary_cup(cup: Container, depth_scale: float, flare_scale: float) -> Container:
    """The cup with its inner depth scaled and its widening above the floor scaled (the floor
    radius, the walls and the name kept)."""
    if depth_scale == 1.0 and flare_scale == 1.0:
        return cup
    z = tuple(depth_scale * np.asarray(cup.profile_z, float))
    r0 = cup.profile_r[0]
    r = tuple(r0 + flare_scale * (np.asarray(cup.profile_r, float) - r0))
    return replace(cup, profile_z=z, profile_r=r)


def vary_liquid(liquid: Liquid, viscosity_scale: float) -> Liquid:
    """The liquid with its viscosity scaled."""
    if viscosity_scale == 1.0:
        return liquid
    return replace(liquid, viscosity=liquid.viscosity * viscosity_scale)


def vary_camera(
    config: CameraConfig, pitch_deg: float, yaw_deg: float, shift_mm: tuple[float, float, float]
) -> CameraConfig:
    """The camera moved by ``shift_mm`` (world frame) and its optical axis turned by ``pitch_deg``
    about its image's horizontal axis and ``yaw_deg`` about its vertical one."""
    if pitch_deg == 0.0 and yaw_deg == 0.0 and not any(shift_mm):
        return config
    rot = config.rotation()  # columns: right, down, forward
    pos = np.asarray(config.position, float)
    fwd = np.asarray(config.target, float) - pos
    fwd = _turn(fwd, rot[:, 0], math.radians(pitch_deg))
    fwd = _turn(fwd, rot[:, 1], math.radians(yaw_deg))
    new_pos = pos + 1e-3 * np.asarray(shift_mm, float)
    return replace(config, position=tuple(new_pos.tolist()), target=tuple((new_pos + fwd).tolist()))


def _turn(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``v`` rotated by ``angle`` (rad) about the unit ``axis`` (Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1.0 - c)
