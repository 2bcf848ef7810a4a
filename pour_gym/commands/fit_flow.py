"""``pour-gym fit-flow``: fit the reduced-order liquid's constants against the particle liquid.

A few scripted pours (tilt, hold, back; conditions apart from the ones the tests compare on) are
simulated with the particle liquid, recording the bottle's pose at every substep and the cup's
volume at every control step. The reduced-order liquid is replayed on exactly those poses, and
its discharge coefficient, viscous factor and head lag are chosen to minimise the RMS difference
of the cup volume curves (Nelder-Mead, log-parameters). The crater the camera sees under the
stream (:class:`~pour_gym.liquid.surface.CraterConfig`) is fitted next, on the same pours, to the
particles' reconstructed surfaces: its four constants minimise the RMS difference of the two
surfaces about their own means over the cup's inner part (:func:`surface_rms`). The result goes
to ``--out`` (default
``flow.yml`` in the working directory) with the command that produced it; copying it over the
packaged ``pour_gym/data/flow.yml`` makes it the default.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from pour_gym.commands.pours import tilt_hold_back
from pour_gym.liquid.flow import FLOW_FILE, FlowConfig, FlowLiquid
from pour_gym.liquid.surface import CraterConfig, HeightField
from pour_gym.sim.world import PourWorld, WorldConfig
from pour_gym.world.catalog import get_bottle, get_cup, get_liquid
from pour_gym.world.transforms import Pose

#: (liquid, bottle, initial volume ml, hold angle deg, hold s).
RECORDINGS = [
    ("water", "small_opening", 300.0, 100.0, 1.5),
    ("water", "small_opening", 450.0, 88.0, 2.0),
    ("water", "wide_opening", 250.0, 97.0, 1.0),
    ("olive_oil", "small_opening", 300.0, 100.0, 2.0),
    ("olive_oil", "wide_opening", 350.0, 92.0, 1.5),
]
#: Pours the fits never see, on which ``tests/test_flow.py`` holds the crater's fit.
HELD_OUT = [
    ("water", "wide_opening", 400.0, 95.0, 1.5),
    ("olive_oil", "small_opening", 400.0, 95.0, 2.0),
]
#: Cell of the grid on which two surfaces are compared, m, and the margin kept from the wall.
_COMPARE_CELL, _COMPARE_MARGIN = 0.0025, 0.006


def record(
    liquid: str,
    bottle: str,
    volume: float,
    angle_deg: float,
    hold_s: float,
    config: WorldConfig | None = None,
    settle_s: float = 1.5,
) -> dict:
    """One scripted pour: substep poses, and per control step the cup volume, ml, and the
    liquid's surface in the cup (None while it is dry or flat).

    Args:
        liquid, bottle: Catalog names (the cup is the blue one).
        volume: Initial volume, ml.
        angle_deg: Hold angle, deg.
        hold_s: Hold time, s.
        config: World configuration (default: the particle liquid).
        settle_s: Time upright at the end, s.
    """
    world = PourWorld(liquid, bottle, "blue", config)
    world.reset(volume)
    poses = [world.bottle_pose()]
    fields: list[HeightField | None] = []

    def on_step(r) -> None:
        poses.extend(r.poses)
        fields.append(world.liquid.view().field)

    recs = tilt_hold_back(world, np.radians(angle_deg), hold_s, settle_s=settle_s, on_step=on_step)
    world.close()
    return {
        "liquid": liquid,
        "bottle": bottle,
        "volume": volume,
        "poses": poses,
        "substeps": world.config.substeps,
        "dt": world.config.pbf.substep,
        "cup_ml": np.array([r.volumes.cup_ml for r in recs]),
        "cup_pose": world.scene.cup_pose,
        "fields": fields,
    }


def replay(rec: dict, config: FlowConfig, fields: list | None = None) -> np.ndarray:
    """Cup volume per control step of the reduced-order liquid on a recording's poses, ml
    (and its surface per control step appended to ``fields``, when given)."""
    liq = FlowLiquid(
        get_liquid(rec["liquid"]),
        get_bottle(rec["bottle"]),
        get_cup("blue"),
        rec["cup_pose"],
        config,
    )
    poses, n = rec["poses"], rec["substeps"]
    liq.reset(poses[0], rec["volume"])
    out = []
    for k in range(len(rec["cup_ml"])):
        liq.advance(poses[1 + k * n : 1 + (k + 1) * n], rec["dt"])
        out.append(liq.volumes().cup_ml)
        if fields is not None:
            view = liq.view()
            fields.append(view.field if view.field is not None else view.surface_z)
    return np.array(out)


def _compare_points(cup_pose: Pose, radius: float) -> np.ndarray:
    """(2, M) world x, y of the comparison grid inside ``radius`` of the cup's axis, m."""
    g = np.arange(-radius, radius + 1e-12, _COMPARE_CELL)
    gx, gy = np.meshgrid(g, g)
    inside = np.hypot(gx, gy) < radius
    c = np.asarray(cup_pose.position, float)
    return np.stack([gx[inside] + c[0], gy[inside] + c[1]])


def _about_mean(surface, pts: np.ndarray) -> np.ndarray:
    """A surface's heights at ``pts`` about their mean, m (zeros for a flat one)."""
    if isinstance(surface, HeightField):
        z = surface.at(pts[0], pts[1])
        return z - z.mean()
    return np.zeros(pts.shape[1])


def surface_rms(rec: dict, config: FlowConfig) -> float:
    """RMS difference between the reduced model's surface and the particles', each about its
    own mean, over the cup's floor (``_COMPARE_MARGIN`` inside its wall) and the control steps
    where the particles' cup holds liquid, mm."""
    flow_fields: list = []
    replay(rec, config, flow_fields)
    cup = get_cup("blue")
    pts = _compare_points(rec["cup_pose"], cup.bottom_radius - _COMPARE_MARGIN)
    sq = [
        np.mean((_about_mean(f, pts) - _about_mean(p, pts)) ** 2)
        for f, p in zip(flow_fields, rec["fields"], strict=True)
        if p is not None
    ]
    return float(np.sqrt(np.mean(sq)) * 1e3) if sq else 0.0


def fit_crater(
    recordings: list[dict], base: FlowConfig, progress=None
) -> tuple[CraterConfig, dict]:
    """Crater constants minimising the mean square of :func:`surface_rms` over the
    recordings (the volume constants ``base`` kept); and the per-pour RMS, mm."""
    from dataclasses import replace

    from scipy.optimize import minimize

    def config(x):
        return replace(
            base,
            crater=CraterConfig(
                gain=float(np.exp(x[0])),
                frequency_hz=float(np.exp(x[1])),
                damping=float(np.exp(x[2])),
                width=float(np.exp(x[3])),
            ),
        )

    def loss(x):
        cfg = config(x)
        if progress is not None:
            progress.update(1)
        return float(np.mean([surface_rms(r, cfg) ** 2 for r in recordings]))

    x0 = np.log([20.0, 3.0, 0.5, 0.01])
    res = minimize(
        loss, x0, method="Nelder-Mead", options={"xatol": 0.01, "fatol": 1e-3, "maxfev": 160}
    )
    best = config(res.x)
    rms = {_name(r): surface_rms(r, best) for r in recordings}
    return best.crater, rms


def _name(rec: dict) -> str:
    return f"{rec['liquid']}/{rec['bottle']}/{rec['volume']:.0f}"


def fit(recordings: list[dict], progress=None) -> tuple[FlowConfig, dict]:
    """Constants minimising the cup-volume RMS over the recordings; and the per-pour RMS, ml."""
    from scipy.optimize import minimize

    def config(x):
        return FlowConfig(
            discharge=float(np.exp(x[0])),
            viscous_drag=float(np.exp(x[1])),
            lag_s=float(np.exp(x[2])),
        )

    def loss(x):
        cfg = config(x)
        err = [np.mean((replay(r, cfg) - r["cup_ml"]) ** 2) for r in recordings]
        if progress is not None:
            progress.update(1)
        return float(np.mean(err))

    x0 = np.log([0.6, 0.01, 0.1])
    res = minimize(
        loss, x0, method="Nelder-Mead", options={"xatol": 0.01, "fatol": 0.01, "maxfev": 200}
    )
    best = config(res.x)
    rms = {
        _name(r): float(np.sqrt(np.mean((replay(r, best) - r["cup_ml"]) ** 2))) for r in recordings
    }
    return best, rms


def save_recordings(recs: list[dict], path: Path) -> None:
    """Keep the particle recordings (poses and cup volumes) so that a refit needs no rerun."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for i, r in enumerate(recs):
        arrays[f"{i}_R"] = np.array([p.rotation for p in r["poses"]])
        arrays[f"{i}_t"] = np.array([p.position for p in r["poses"]])
        arrays[f"{i}_cup_ml"] = r["cup_ml"]
        # The surfaces: one grid per pour (NaN where a step had none), and the grid's place.
        grids = [f for f in r["fields"] if f is not None]
        if grids:
            shape = max(g.z.shape for g in grids)
            z = np.full((len(r["fields"]), *shape), np.nan, np.float32)
            geo = np.full((len(r["fields"]), 4), np.nan)
            for k, f in enumerate(r["fields"]):
                if f is not None:
                    z[k, : f.z.shape[0], : f.z.shape[1]] = f.z
                    geo[k] = (f.x0, f.y0, f.cell, f.floor_z)
            arrays[f"{i}_field_z"], arrays[f"{i}_field_geo"] = z, geo
    meta = [{k: r[k] for k in ("liquid", "bottle", "volume", "substeps", "dt")} for r in recs]
    np.savez_compressed(path, meta=np.array(yaml.safe_dump(meta)), **arrays)


def load_recordings(path: Path, cup_pose: Pose) -> list[dict]:
    """Recordings written by :func:`save_recordings`."""
    data = np.load(path)
    meta = yaml.safe_load(str(data["meta"]))
    return [
        {
            **m,
            "cup_pose": cup_pose,
            "cup_ml": data[f"{i}_cup_ml"],
            "poses": [Pose(t, R) for t, R in zip(data[f"{i}_t"], data[f"{i}_R"], strict=True)],
            "fields": _load_fields(data, i, len(data[f"{i}_cup_ml"])),
        }
        for i, m in enumerate(meta)
    ]


def _load_fields(data, i: int, n: int) -> list[HeightField | None]:
    if f"{i}_field_z" not in data:
        return [None] * n
    out: list[HeightField | None] = []
    for z, geo in zip(data[f"{i}_field_z"], data[f"{i}_field_geo"], strict=True):
        if np.isnan(geo[0]):
            out.append(None)
            continue
        rows = ~np.all(np.isnan(z), axis=1)
        cols = ~np.all(np.isnan(z), axis=0)
        out.append(HeightField(*geo[:3], z[np.ix_(rows, cols)].astype(float), geo[3]))
    return out


def main(dry_run: bool = False, recordings: str | None = None, out: str = FLOW_FILE) -> dict:
    """Record (or load), fit, print and write the constants.

    Args:
        dry_run: Print only.
        recordings: An ``.npz`` of particle recordings: loaded if it exists (no particle runs),
            else written after recording.
        out: Where the constants are written (YAML).
    """
    from tqdm import tqdm

    path = Path(recordings) if recordings else None
    if path is not None and path.exists():
        world = PourWorld("water", "small_opening", "blue")
        recs = load_recordings(path, world.scene.cup_pose)
        world.close()
    else:
        recs = [record(*c) for c in tqdm(RECORDINGS, desc="particle pours", unit="pour")]
        if path is not None:
            save_recordings(recs, path)
    with tqdm(desc="fitting the flow", unit="eval") as bar:
        best, rms = fit(recs, bar)
    with tqdm(desc="fitting the crater", unit="eval") as bar:
        crater, surface = fit_crater(recs, best, bar)
    flat = {_name(r): surface_rms(r, replace(best, crater=CraterConfig())) for r in recs}
    data = {
        "discharge": round(best.discharge, 5),
        "viscous_drag": round(best.viscous_drag, 6),
        "lag_s": round(best.lag_s, 5),
        "cup_rms_ml": {k: round(v, 3) for k, v in rms.items()},
        "crater": {
            "gain": round(crater.gain, 4),
            "frequency_hz": round(crater.frequency_hz, 4),
            "damping": round(crater.damping, 4),
            "width": round(crater.width, 6),
        },
        "surface_rms_mm": {k: round(v, 3) for k, v in surface.items()},
        "flat_surface_rms_mm": {k: round(v, 3) for k, v in flat.items()},
    }
    command = " ".join(["pour-gym", *sys.argv[1:]]) if sys.argv[1:] else "pour-gym fit-flow"
    text = (
        "# Fitted by `pour-gym fit-flow` (pour_gym/commands/fit_flow.py) against the particle\n"
        "# liquid on\n"
        f"# {[list(c) for c in RECORDINGS]}\n"
        f"# command: {command}\n" + yaml.safe_dump(data, sort_keys=False)
    )
    print(text)
    if not dry_run:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
        packaged = resources.files("pour_gym.data").joinpath(FLOW_FILE)
        print(f"wrote {out}; to make it the default: cp {out} {packaged}")
    return data
