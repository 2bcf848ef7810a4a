"""``pour-gym fit-kalman``: fit the Kalman filter's R and q from recorded simulated pours.

For each optical class (transparent: water; opaque: milk) a few scripted pours are recorded with
conditions outside the evaluation grid. R is the mean squared error of the per-frame height
(after Eq. 1) against the ground truth; q is the value on a log grid whose filtered heights have
the lowest RMS error against the ground truth on the recordings, given that R. The result is
written to ``--out`` (default ``kalman.yml`` in the working directory) with the command that
produced it; copying it over the packaged ``pour_gym/data/kalman.yml`` makes it the default.
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from pour_gym.commands.pours import tilt_hold_back
from pour_gym.sensing.height import HeightSensing
from pour_gym.sensing.kalman import KALMAN_FILE, HeightFilter, KalmanParams
from pour_gym.sim.world import PourWorld, WorldConfig

#: (liquid, initial volume ml, tilt deg, hold s, seed): off the grid's 50 ml steps.
RECORDINGS = {
    "transparent": [("water", 330.0, 97.0, 2.0, 11), ("water", 430.0, 92.0, 2.5, 12)],
    "opaque": [("milk", 330.0, 97.0, 2.0, 13), ("milk", 430.0, 92.0, 2.5, 14)],
}


def record_pour(liquid, volume, tilt_deg, hold_s, seed, progress=None):
    """Per-step (measured height or None, true height) of one scripted pour, mm."""
    world = PourWorld(liquid, "small_opening", "blue")
    world.reset(volume)
    rng = np.random.default_rng(seed)
    sensing = HeightSensing(world)
    sensing.reset(rng)
    meas, truth = [], []

    def on_step(_record) -> None:
        meas.append(sensing.step(rng).measured_mm)
        truth.append(world.true_height_mm())
        if progress is not None:
            progress.update(1)

    tilt_hold_back(world, np.radians(tilt_deg), hold_s, settle_s=1.5, on_step=on_step)
    world.close()
    return meas, truth


def _filtered_rms(recordings, params: KalmanParams, dt: float) -> float:
    err = []
    for ms, ts in recordings:
        f = HeightFilter(params, dt)
        for m, t in zip(ms, ts, strict=True):
            h, _ = f.step(m)
            if f.initialized:
                err.append(h - t)
    return float(np.sqrt(np.mean(np.square(err))))


def fit(recordings, dt: float) -> tuple[KalmanParams, dict]:
    """R: mean squared error of the measurements; q: the one whose filtered heights track the
    ground truth best (lowest RMS) on the recordings, from a log grid."""
    err = np.concatenate(
        [[m - t for m, t in zip(ms, ts, strict=True) if m is not None] for ms, ts in recordings]
    )
    r = float(np.mean(err**2))
    qs = np.logspace(0, 4, 33)
    rms = [_filtered_rms(recordings, KalmanParams(r, float(q)), dt) for q in qs]
    q = float(qs[int(np.argmin(rms))])
    return KalmanParams(r, q), {
        "frames": int(len(err)),
        "bias_mm": float(np.mean(err)),
        "measurement_rms_mm": float(np.sqrt(r)),
        "filtered_rms_mm": float(min(rms)),
    }


def main(write: bool = True, out_path: str = KALMAN_FILE) -> dict:
    """Record, fit, print and (unless ``write`` is False) write the parameters to ``out_path``.

    Args:
        write: Write the YAML.
        out_path: Where to write it.
    """
    from tqdm import tqdm

    out = {}
    dt = WorldConfig().control_dt  # the recordings run at the env's default control rate
    for cls, runs in RECORDINGS.items():
        recs = []
        with tqdm(desc=f"recording {cls} pours", unit="step") as bar:
            for run in runs:
                recs.append(record_pour(*run, progress=bar))
        params, info = fit(recs, dt)
        out[cls] = {"r_mm2": round(params.r, 5), "q_mm2_per_s3": round(params.q, 3), **info}
        print(
            f"{cls}: R = {params.r:.4f} mm^2, q = {params.q:.1f} mm^2/s^3 "
            f"({info['frames']} frames, bias {info['bias_mm']:+.2f} mm)"
        )
    if write:
        path = Path(out_path)
        header = (
            "# Fitted by `pour-gym fit-kalman` (pour_gym/commands/fit_kalman.py) from simulated\n"
            "# pours:\n"
            f"# {yaml.safe_dump(RECORDINGS, default_flow_style=True, width=10**6).strip()}\n"
            f"# command: {' '.join(['pour-gym', *sys.argv[1:]]) or 'pour-gym fit-kalman'}\n"
        )
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(header + yaml.safe_dump(out, sort_keys=False))
        packaged = resources.files("pour_gym.data").joinpath(KALMAN_FILE)
        print(f"wrote {path}; to make it the default: cp {path} {packaged}")
    return out
