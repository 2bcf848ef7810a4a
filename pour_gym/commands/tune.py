"""``pour-gym tune``: tune a baseline controller's gains on conditions outside the grid.

Runs every gain combination of the agent's grid (:data:`GRIDS`) on the pours of
:data:`CONDITIONS` (all three cups, both bottles, all five liquids; volumes and targets between
the grid's values, other seeds), scores each by mean absolute error + 0.5 x spill, and writes the
best to ``--out`` (default ``p_controller.yml`` in the working directory) under the agent's
section; copying it over ``agents/p_controller.yml`` makes the gains the default.

Only gains whose tuning pours last at most :data:`MAX_MEAN_POUR_S` on average compete (the
others rank after them): scored on accuracy alone, any controller whose stop comes late learns to
crawl (the paper's controller at kp 0.0002 with a 0.05 rad/s search pours for 45-60 s, and with
those gains its grid pours of milk to 60 mm ran into the episode's 60 s limit), which no robot's
operator would accept.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from pour_gym.commands.evaluate import PourSpec, run_pour
from pour_gym.task import TUNING_POURS

#: Gain grids per agent spec, and the section of p_controller.yml they fill.
GRIDS = {
    "p-controller": (
        "paper",
        {"kp": [0.0002, 0.0005, 0.001, 0.002], "search_speed": [0.05, 0.08, 0.12, 0.2]},
    ),
    "p-controller-rate": (
        "rate",
        {"kh": [0.1, 0.2, 0.3, 0.6], "kv": [0.005, 0.01, 0.02], "search_speed": [0.08, 0.15]},
    ),
    "p-controller-lead": (
        "lead",
        {
            "kh": [0.15, 0.3, 0.6],
            "kv": [0.01, 0.02],
            "lead_s": [0.3, 0.6, 0.9],
            "search_speed": [0.08, 0.15],
        },
    ),
}
#: Longest mean pour time of the tuning pours for gains to compete, s: half the episode's limit.
MAX_MEAN_POUR_S = 30.0
CONDITIONS = [
    PourSpec("tune", f"{liq}/{b}/{c}", liq, b, c, v, t, 0.0, 101 + i)
    for i, (liq, b, c, v, t) in enumerate(TUNING_POURS)
]


def _job(args):
    agent, gains, spec, liquid_model, env_kwargs = args
    spec_str = agent + ":" + ",".join(f"{k}={v}" for k, v in gains.items())
    return gains, spec, run_pour(spec, spec_str, liquid_model, env_kwargs)


def _tune(agent, grid, workers, liquid_model, env_kwargs=None, desc="tuning"):
    """Score every gain combination; returns ranked [(gains tuple, scores)] (those within
    :data:`MAX_MEAN_POUR_S` first), signed errors by gains and by (gains, liquid opaque?), and
    mean pour times by gains."""
    from pour_gym.world.catalog import get_liquid

    combos = [dict(zip(grid, vals, strict=True)) for vals in itertools.product(*grid.values())]
    jobs = [(agent, g, s, liquid_model, env_kwargs) for g in combos for s in CONDITIONS]
    scores: dict = {}
    signed: dict = {}
    times: dict = {}
    with mp.get_context("spawn").Pool(workers) as pool:
        for gains, spec, row in tqdm(pool.imap_unordered(_job, jobs), total=len(jobs), desc=desc):
            key = tuple(gains.items())
            scores.setdefault(key, []).append(row["abs_error_mm"] + 0.5 * row["spill_ml"])
            times.setdefault(key, []).append(row["duration_s"])
            opaque = not get_liquid(spec.liquid).transparent
            signed.setdefault((key, "all"), []).append(row["error_mm"])
            signed.setdefault((key, "opaque" if opaque else "transparent"), []).append(
                row["error_mm"]
            )
    mean_time = {k: float(np.mean(v)) for k, v in times.items()}
    ranked = sorted(
        scores.items(), key=lambda kv: (mean_time[kv[0]] > MAX_MEAN_POUR_S, np.mean(kv[1]))
    )
    stats = {k: float(np.mean(v)) for k, v in signed.items()}
    # Standard error of each mean signed error (its resolution on these few pours).
    stats.update(
        {(*k, "se"): float(np.std(v, ddof=1) / np.sqrt(len(v))) for k, v in signed.items()}
    )
    return ranked, stats, mean_time


def main(
    agent: str = "p-controller",
    workers: int = 2,
    out: str = "p_controller.yml",
    liquid_model: str = "flow",
) -> dict:
    """Tune, print the best five, write the best gains to ``out``; returns them.

    Raises:
        ValueError: on an agent without a grid.
    """
    if agent not in GRIDS:
        raise ValueError(f"cannot tune {agent!r}; valid: {', '.join(GRIDS)}")
    section, grid = GRIDS[agent]
    ranked, signed, mean_time = _tune(agent, grid, workers, liquid_model)
    for g, sc in ranked[:5]:
        print(
            dict(g),
            f"score {np.mean(sc):.2f}",
            f"mean signed {signed[(g, 'all')]:+.2f} mm",
            f"mean pour {mean_time[g]:.1f} s",
        )
    best = dict(ranked[0][0])
    path = Path(out)
    data = yaml.safe_load(path.read_text()) if path.exists() else {}
    data = data or {}
    data[section] = {
        "gains": best,
        "score_mm": round(float(np.mean(ranked[0][1])), 4),
        "mean_signed_mm": round(signed[(ranked[0][0], "all")], 4),
        "mean_pour_s": round(mean_time[ranked[0][0]], 2),
        "max_mean_pour_s": MAX_MEAN_POUR_S,
        "command": f"pour-gym tune --agent {agent} --liquid-model {liquid_model}",
        "grid": grid,
        "conditions": [list(c) for c in TUNING_POURS],
    }
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    print(
        f"wrote {out} [{section}]: {best}; to make the gains the default: "
        f"cp {out} agents/p_controller.yml"
    )
    return best


#: Sensing latencies tried by :func:`calibrate_latency`, s; the actuation latency is one
#: control period (the arm's command path).
SENSING_LATENCIES_S = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8)
ACTUATION_LATENCY_S = 0.1
#: The paper's over-pour of opaque liquids (Sec. 4.1: "this delay accounts for only around
#: 2 mm additional liquid").
PAPER_OPAQUE_OVERPOUR_MM = 2.0


def _choose(rows: list[dict]) -> dict:
    """The smallest latency whose over-pour is within one standard error of the paper's 2 mm
    (the tuning pours cannot tell those apart, and the least delay that explains the over-pour
    is the one to model); without one, the closest."""
    for r in sorted(rows, key=lambda r: r["sensing_latency_s"]):
        if abs(r["opaque_signed_mm"] - PAPER_OPAQUE_OVERPOUR_MM) <= r["opaque_signed_se_mm"]:
            return r
    return min(rows, key=lambda r: abs(r["opaque_signed_mm"] - PAPER_OPAQUE_OVERPOUR_MM))


def calibrate_latency(
    workers: int = 2, out: str = "latency.yml", liquid_model: str = "flow"
) -> dict:
    """Choose the sensing latency at which the paper's controller, tuned at that latency on the
    tuning conditions, over-pours opaque liquids by the paper's ~2 mm; write the table.

    Every candidate latency gets its own gains (the paper tuned its controller on its robot),
    so the latency is calibrated against the paper's number, never against the grid. Of the
    latencies that match it within the tuning pours' resolution, the smallest is chosen
    (:func:`_choose`).
    """
    section, grid = GRIDS["p-controller"]
    rows = []
    for lat in SENSING_LATENCIES_S:
        kw = {"sensing_latency_s": lat, "actuation_latency_s": ACTUATION_LATENCY_S}
        ranked, signed, mean_time = _tune(
            "p-controller", grid, workers, liquid_model, kw, desc=f"latency {lat:.1f} s"
        )
        best = ranked[0][0]
        rows.append(
            {
                "sensing_latency_s": lat,
                "actuation_latency_s": ACTUATION_LATENCY_S,
                "gains": dict(best),
                "score_mm": round(float(np.mean(ranked[0][1])), 3),
                "opaque_signed_mm": round(signed[(best, "opaque")], 3),
                "opaque_signed_se_mm": round(signed[(best, "opaque", "se")], 3),
                "transparent_signed_mm": round(signed[(best, "transparent")], 3),
                "mean_pour_s": round(mean_time[best], 2),
            }
        )
        print(rows[-1])
    chosen = _choose(rows)
    command = f"pour-gym tune --calibrate-latency --liquid-model {liquid_model}"
    data = {
        "chosen": chosen,
        "candidates": rows,
        "target_opaque_signed_mm": PAPER_OPAQUE_OVERPOUR_MM,
        "conditions": [list(c) for c in TUNING_POURS],
        "command": command,
    }
    Path(out).write_text(yaml.safe_dump(data, sort_keys=False))
    print(f"wrote {out}: chosen {chosen}")
    return chosen
