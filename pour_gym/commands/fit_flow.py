"""``pour-gym fit-flow``: fit the reduced-order liquid's constants against the particle liquid.

A few scripted pours (tilt, hold, back; conditions apart from the ones the tests compare on) are
simulated with the particle liquid, recording the bottle's pose at every substep and the cup's
volume at every control step. The reduced-order liquid is replayed on exactly those poses, and
its discharge coefficient, viscous factor and head lag are chosen to minimise the RMS difference
of the cup volume curves (Nelder-Mead, log-parameters). The result goes to ``--out`` (default
``flow.yml`` in the working directory) with the command that produced it; copying it over the
packaged ``pour_gym/data/flow.yml`` makes it the default.
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from pour_gym.commands.pours import tilt_hold_back
from pour_gym.liquid.flow import FLOW_FILE, FlowConfig, FlowLiquid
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


def record(
    liquid: str,
    bottle: str,
    volume: float,
    angle_deg: float,
    hold_s: float,
    config: WorldConfig | None = None,
    settle_s: float = 1.5,
) -> dict:
    """One scripted pour: substep poses, and per control step the cup volume, ml.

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
    recs = tilt_hold_back(
        world,
        np.radians(angle_deg),
        hold_s,
        settle_s=settle_s,
        on_step=lambda r: poses.extend(r.poses),
    )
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
    }


def replay(rec: dict, config: FlowConfig) -> np.ndarray:
    """Cup volume per control step of the reduced-order liquid on a recording's poses, ml."""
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
    return np.array(out)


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
        f"{r['liquid']}/{r['bottle']}/{r['volume']:.0f}": float(
            np.sqrt(np.mean((replay(r, best) - r["cup_ml"]) ** 2))
        )
        for r in recordings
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
        }
        for i, m in enumerate(meta)
    ]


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
    with tqdm(desc="fitting", unit="eval") as bar:
        best, rms = fit(recs, bar)
    data = {
        "discharge": round(best.discharge, 5),
        "viscous_drag": round(best.viscous_drag, 6),
        "lag_s": round(best.lag_s, 5),
        "cup_rms_ml": {k: round(v, 3) for k, v in rms.items()},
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
