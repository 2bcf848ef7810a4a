"""``pour-gym tune``: tune the P-controller's gains on conditions outside the evaluation grid.

Runs every gain combination of ``GRID`` on the pours of ``CONDITIONS`` (volumes and targets off
the grid's steps, other seeds), scores each by mean absolute error + spill, and writes the best
to ``--out`` (default ``p_controller.yml`` in the working directory); copying it over
``agents/p_controller.yml`` makes the gains the default.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from pour_gym.commands.evaluate import PourSpec, run_pour

GRID = {
    "kh": [0.3, 0.6],
    "kv": [0.02, 0.05],
    "max_rate_mm_s": [15.0],
    "search_speed": [0.15],
    "stop_margin_mm": [1.0],
    "lead_s": [0.3, 0.6],
}
CONDITIONS = [
    PourSpec("tune", "w", "water", "small_opening", "blue", 375.0, 45.0, 0.0, 101),
    PourSpec("tune", "m", "milk", "small_opening", "blue", 325.0, 35.0, 0.0, 102),
    PourSpec("tune", "mt", "milk", "small_opening", "text", 275.0, 55.0, 0.0, 103),
]


def _job(args):
    gains, spec = args
    agent = "p-controller:" + ",".join(f"{k}={v}" for k, v in gains.items())
    return gains, run_pour(spec, agent)


def main(workers: int = 2, out: str = "p_controller.yml") -> dict:
    """Tune, print the best five, write the best gains to ``out``; returns them."""
    combos = [dict(zip(GRID, vals, strict=True)) for vals in itertools.product(*GRID.values())]
    jobs = [(g, s) for g in combos for s in CONDITIONS]
    scores: dict = {}
    signed: dict = {}
    with mp.get_context("spawn").Pool(workers) as pool:
        for gains, row in tqdm(pool.imap(_job, jobs), total=len(jobs), desc="tuning"):
            scores.setdefault(tuple(gains.items()), []).append(
                row["abs_error_mm"] + 0.5 * row["spill_ml"]
            )
            signed.setdefault(tuple(gains.items()), []).append(row["error_mm"])
    ranked = sorted(scores.items(), key=lambda kv: np.mean(kv[1]))
    for g, s in ranked[:5]:
        print(dict(g), f"score {np.mean(s):.2f}", "signed errors mm", np.round(signed[g], 2))
    best = dict(ranked[0][0])
    data = {"gains": best, "score_mm": float(np.mean(ranked[0][1])),
            "command": "pour-gym tune", "grid": GRID,
            "conditions": [s.__dict__ for s in CONDITIONS]}  # fmt: skip
    Path(out).write_text(yaml.safe_dump(data, sort_keys=False))
    print(f"wrote {out}: {best}; to make the gains the default: cp {out} agents/p_controller.yml")
    return best
