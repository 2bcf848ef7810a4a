"""Per-condition statistics of finished pours, shared by the report and the findings."""

from __future__ import annotations

import numpy as np

from pour_gym.world.catalog import CUPS

#: Worst 10-pour trial per cup in ml, Do & Burgard Sec. 4.7, and Schenck & Fox's mean error.
PAPER_WORST_ML = {"blue": 23.9, "text": 13.2, "patterned": 30.5}
SCHENCK_FOX_ML = 38.0


def summarize(rows: list[dict]) -> tuple[list[dict], list[dict]]:
    """Per-condition statistics, and the per-cup worst 10-pour trial in ml."""
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["experiment"], r["liquid"], r["condition"]), []).append(r)
    table = []
    for (exp, liq, cond), rs in groups.items():
        e = np.array([r["abs_error_mm"] for r in rs])
        table.append(
            {
                "experiment": exp,
                "liquid": liq,
                "condition": cond,
                "n": len(rs),
                "mean_abs_mm": float(e.mean()),
                "std_mm": float(e.std()),
                "max_mm": float(e.max()),
                "mean_signed_mm": float(np.mean([r["error_mm"] for r in rs])),
                "mean_abs_ml": float(np.mean([r["abs_error_ml"] for r in rs])),
                "spill_ml": float(np.mean([r["spill_ml"] for r in rs])),
                "time_s": float(np.mean([r["duration_s"] for r in rs])),
                "success": float(np.mean([r["success"] for r in rs])),
                "cup": rs[0]["cup"],
            }
        )
    worst = []
    for cup in CUPS:
        cands = [t for t in table if t["cup"] == cup]
        if cands:
            w = max(cands, key=lambda t: t["mean_abs_ml"])
            worst.append(
                {
                    "cup": cup,
                    "worst_ml": w["mean_abs_ml"],
                    "trial": w,
                    "paper_ml": PAPER_WORST_ML[cup],
                }
            )
    return table, worst
