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


#: Standard errors an effect of :func:`physics_effects` must exceed to be told from the scatter
#: (about a 5 % chance that any of ~20 parameters passes by chance).
CLEAR_EFFECT_SE = 3.0


def physics_effects(rows: list[dict], prefix: str = "physics_") -> list[dict]:
    """How each randomised parameter of a run bears on its error, largest effect first.

    The pours are split into thirds by the parameter's drawn value; for each third the mean
    abs error (mm) and its standard error. The effect is the difference between the two outer
    thirds' means (the worse end's minus the other's), with its standard error: the parameters
    are drawn independently, so each third holds the others' spread alike. With many
    parameters tested, an effect within about three standard errors of 0 is the pours' scatter
    (:data:`CLEAR_EFFECT_SE`).

    Returns:
        One dict per ``physics_*`` column: ``name``, ``thirds`` (low, mid, high: (lo value,
        hi value, mean abs mm, standard error mm)), ``effect_mm``, ``effect_se_mm``,
        ``worst`` ("low" or "high"). Empty without such columns.
    """
    names = [k[len(prefix) :] for k in (rows[0] if rows else {}) if k.startswith(prefix)]
    err = np.array([r["abs_error_mm"] for r in rows])
    out = []
    for name in names:
        x = np.array([r[prefix + name] for r in rows])
        order = np.argsort(x, kind="stable")
        thirds = []
        for part in np.array_split(order, 3):
            e = err[part]
            se = float(e.std(ddof=1) / np.sqrt(len(e))) if len(e) > 1 else float("nan")
            thirds.append((float(x[part].min()), float(x[part].max()), float(e.mean()), se))
        low, high = thirds[0], thirds[2]
        out.append(
            {
                "name": name,
                "thirds": thirds,
                "effect_mm": abs(high[2] - low[2]),
                "effect_se_mm": float(np.hypot(low[3], high[3])),
                "worst": "high" if high[2] >= low[2] else "low",
            }
        )
    return sorted(out, key=lambda d: -d["effect_mm"])
