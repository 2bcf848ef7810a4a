"""The paper's findings (Do & Burgard, Sec. 4), checked against a grid run.

Each finding is the paper's claim in its words, the paper's number where it gives one, and a
criterion that turns the claim into a test of a run's ``pours.csv``: ``reproduced`` when the run
meets the claim, ``partly`` when it meets a weaker form of it (named in the criterion), ``not``
otherwise, ``n/a`` when the run lacks the experiment. The thresholds read the paper's words
("minor", "slight", "not very large") as at most about one to two millimetres, the size of the
paper's own differences; they were set from the paper's text, not from any run.

``pour-gym report DIR`` writes ``findings.md`` for one run; ``pour-gym report DIR --findings
OTHER ...`` prints one table with a column per run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pour_gym.commands.evaluate.stats import PAPER_WORST_ML, SCHENCK_FOX_ML, summarize

TRANSPARENT = ("water", "carbonated_water", "olive_oil")
OPAQUE = ("milk", "orange_juice")


def _sel(rows, experiment=None, **eq):
    return [
        r
        for r in rows
        if (experiment is None or r["experiment"] == experiment)
        and all(r[k] == v for k, v in eq.items())
    ]


def _mean(rows, key="abs_error_mm"):
    return float(np.mean([r[key] for r in rows])) if rows else float("nan")


def _ref(rows, liquid):
    """The paper's reference pours: the liquids experiment (blue bottle, blue cup, empty cup)."""
    return _sel(rows, "liquids", liquid=liquid)


@dataclass(frozen=True)
class Verdict:
    value: str
    verdict: str


@dataclass(frozen=True)
class Finding:
    """One claim of the paper and its test.

    Attributes:
        key: Short name.
        claim: The paper's claim, in its words where short.
        paper: The paper's number, or "" where it gives none.
        criterion: What ``reproduced`` / ``partly`` mean here.
        check: rows -> :class:`Verdict` (value shown, verdict).
    """

    key: str
    claim: str
    paper: str
    criterion: str
    check: Callable[[list[dict]], Verdict]


def _grade(ok: bool, weak: bool) -> str:
    return "reproduced" if ok else ("partly" if weak else "not")


def _overpour(rows):
    rs = _sel(rows, "liquids")
    if not rs:
        return Verdict("", "n/a")
    frac = float(np.mean([r["error_mm"] > 0 for r in rs]))
    return Verdict(f"{100 * frac:.0f} % above target", _grade(frac >= 0.8, frac >= 0.5))


def _opaque_signed(rows):
    rs = [r for liq in OPAQUE for r in _ref(rows, liq)]
    if not rs:
        return Verdict("", "n/a")
    s = _mean(rs, "error_mm")
    return Verdict(f"{s:+.2f} mm", _grade(1.0 <= s <= 3.0, 0.5 <= s <= 4.0))


def _transparent_worse(rows):
    tr = [r for liq in TRANSPARENT for r in _ref(rows, liq)]
    op = [r for liq in OPAQUE for r in _ref(rows, liq)]
    if not tr or not op:
        return Verdict("", "n/a")
    mt, mo = _mean(tr), _mean(op)
    st = float(np.mean([np.std([r["abs_error_mm"] for r in _ref(rows, q)]) for q in TRANSPARENT]))
    so = float(np.mean([np.std([r["abs_error_mm"] for r in _ref(rows, q)]) for q in OPAQUE]))
    return Verdict(
        f"mean {mt:.2f} vs {mo:.2f} mm, std {st:.2f} vs {so:.2f}",
        _grade(mt > mo and st > so, mt > mo or st > so),
    )


def _alike(group):
    def check(rows):
        means = [_mean(_ref(rows, q)) for q in group if _ref(rows, q)]
        if len(means) < 2:
            return Verdict("", "n/a")
        spread = max(means) - min(means)
        return Verdict(f"spread {spread:.2f} mm", _grade(spread <= 1.0, spread <= 2.0))

    return check


def _per_liquid(experiment, fn, ok, weak, fmt):
    """A finding tested on water and milk separately: reproduced if both pass ``ok``, partly if
    both pass ``weak`` or one passes ``ok``."""

    def check(rows):
        vals = {}
        for liq in ("water", "milk"):
            rs = _sel(rows, experiment, liquid=liq)
            if rs:
                vals[liq] = fn(rows, rs, liq)
        if len(vals) < 2 or any(np.isnan(v) for v in vals.values()):
            return Verdict("", "n/a")
        good = [ok(v) for v in vals.values()]
        fair = [weak(v) for v in vals.values()]
        text = ", ".join(f"{liq} {fmt(v)}" for liq, v in vals.items())
        return Verdict(text, _grade(all(good), all(fair) or any(good)))

    return check


def _volume_rise(rows, rs, liq):
    hi = [r for r in rs if r["initial_volume_ml"] == 500.0]
    lo = [r for r in rs if r["initial_volume_ml"] == 350.0]
    return _mean(hi) - _mean(lo) if hi and lo else float("nan")


def _target_spread(rows, rs, liq):
    means = [_mean([r for r in rs if r["target_height_mm"] == t]) for t in (30, 40, 50, 60)]
    means = [m for m in means if not np.isnan(m)]
    return max(means) - min(means) if len(means) > 1 else float("nan")


def _vs_ref(rows, rs, liq):
    ref = _ref(rows, liq)
    return _mean(rs) - _mean(ref) if ref else float("nan")


def _cup_spread(rows, rs, liq):
    means = [_mean(_ref(rows, liq))] + [
        _mean([r for r in rs if r["cup"] == c]) for c in ("text", "patterned")
    ]
    means = [m for m in means if not np.isnan(m)]
    return max(means) - min(means) if len(means) > 1 else float("nan")


def _small_bottom(rows):
    text = _sel(rows, "cups", liquid="water", cup="text")
    ref = _ref(rows, "water")
    if not text or not ref:
        return Verdict("", "n/a")
    d = _mean(text) - _mean(ref)
    return Verdict(f"text - blue {d:+.2f} mm (water)", _grade(d <= 1.0, d <= 2.0))


def _worst_trials(rows):
    worst = _worst_by_cup(rows)
    if len(worst) < 3:
        return Verdict("", "n/a")
    below = all(w[0] < SCHENCK_FOX_ML for w in worst.values())
    water = all(w[1] in TRANSPARENT for w in worst.values())
    near = all(0.5 <= w[0] / PAPER_WORST_ML[c] <= 2.0 for c, w in worst.items())
    text = ", ".join(f"{c} {w[0]:.1f} ml ({w[1]})" for c, w in worst.items())
    return Verdict(text, _grade(below and water and near, below))


def _worst_by_cup(rows, key: str = "worst_ml") -> dict:
    """Per cup: (its worst 10-pour trial's mean abs volume error, ml, or with ``key="mm"`` its
    mean abs height error, mm; that trial's liquid)."""
    return {
        w["cup"]: (w["worst_ml"] if key == "worst_ml" else w["trial"]["mean_abs_mm"],
                   w["trial"]["liquid"])
        for w in summarize(rows)[1]
    }  # fmt: skip


def _alike_in_mm(rows):
    ml, mm = _worst_by_cup(rows), _worst_by_cup(rows, "mm")
    if len(ml) < 3:
        return Verdict("", "n/a")
    spread = max(w[0] for w in mm.values()) / max(min(w[0] for w in mm.values()), 1e-9)
    top = max(ml, key=lambda c: ml[c][0])
    text = ", ".join(f"{c} {w[0]:.2f} mm" for c, w in mm.items()) + f"; most ml: {top}"
    return Verdict(text, _grade(spread <= 1.5 and top == "patterned", spread <= 2.0))


FINDINGS = (
    Finding(
        "over-pour",
        "In almost all cases the robot over-pours (Sec. 4.1)",
        "almost all",
        "reproduced: >= 80 % of the liquids experiment's pours end above target; partly >= 50 %",
        _overpour,
    ),
    Finding(
        "opaque delay",
        "The delay of the stop accounts for around 2 mm additional liquid (opaque liquids)",
        "~ +2 mm",
        "mean signed error of milk and orange juice: reproduced in [+1, +3] mm, partly in "
        "[+0.5, +4]",
        _opaque_signed,
    ),
    Finding(
        "transparent worse",
        "Transparent liquids have higher mean errors and standard deviations than opaque ones",
        "",
        "reproduced: both mean abs error and its std higher; partly: one of them",
        _transparent_worse,
    ),
    Finding(
        "transparent alike",
        "Between the three transparent liquids there is not much variation",
        "",
        "spread of their mean abs errors: reproduced <= 1 mm, partly <= 2 mm",
        _alike(TRANSPARENT),
    ),
    Finding(
        "opaque alike",
        "... and the same can be said of the two opaque liquids",
        "",
        "spread of their mean abs errors: reproduced <= 1 mm, partly <= 2 mm",
        _alike(OPAQUE),
    ),
    Finding(
        "volume rise",
        "A slight increase in mean error as the initial volume increases (500 vs 350 ml)",
        "water +2.4, milk +1.0 mm",
        "mean abs error at 500 minus at 350 ml: reproduced if in (0, 3] mm for both liquids",
        _per_liquid(
            "initial_volume",
            _volume_rise,
            lambda v: 0 < v <= 3.0,
            lambda v: -1.0 <= v <= 3.0,
            lambda v: f"{v:+.2f} mm",
        ),
    ),
    Finding(
        "target height",
        "Different target heights do not have a large influence on the error (30-60 mm)",
        "",
        "spread of the mean abs errors over the targets: reproduced <= 2 mm for both liquids",
        _per_liquid(
            "target_height",
            _target_spread,
            lambda v: v <= 2.0,
            lambda v: v <= 4.0,
            lambda v: f"spread {v:.2f} mm",
        ),
    ),
    Finding(
        "wide opening",
        "A small increase in mean error for the wide opening bottle",
        "water +0.3, milk +0.2 mm",
        "wide minus small opening: reproduced if in [0, 1.5] mm for both liquids; partly "
        "within +-1.5 mm",
        _per_liquid(
            "bottle_opening",
            _vs_ref,
            lambda v: 0 <= v <= 1.5,
            lambda v: abs(v) <= 1.5,
            lambda v: f"{v:+.2f} mm",
        ),
    ),
    Finding(
        "cups alike",
        "The differences in mean error are minor between cups and there is no clear trend",
        "",
        "spread over the three cups: reproduced <= 1.5 mm for both liquids",
        _per_liquid(
            "cups",
            _cup_spread,
            lambda v: v <= 1.5,
            lambda v: v <= 3.0,
            lambda v: f"spread {v:.2f} mm",
        ),
    ),
    Finding(
        "small bottom",
        "A smaller cup bottom (text cup, water: refracted bottom) is not more problematic",
        "",
        "water, text cup minus blue cup: reproduced <= +1 mm, partly <= +2 mm",
        _small_bottom,
    ),
    Finding(
        "pre-fill",
        "Only minor differences between an empty and a partly pre-filled cup",
        "",
        "pre-filled minus empty: reproduced within +-1 mm for both liquids, partly +-2 mm",
        _per_liquid(
            "prefilled",
            _vs_ref,
            lambda v: abs(v) <= 1.0,
            lambda v: abs(v) <= 2.0,
            lambda v: f"{v:+.2f} mm",
        ),
    ),
    Finding(
        "worst trials",
        "Each cup's worst 10-pour trial, all while pouring water, is 23.9 / 13.2 / 30.5 ml "
        "(blue / text / patterned), below Schenck & Fox's 38 ml",
        "23.9 / 13.2 / 30.5 ml",
        "reproduced: each cup's worst trial with a transparent liquid and within a factor of 2 "
        "of the paper's for that cup; partly: all three below 38 ml",
        _worst_trials,
    ),
    Finding(
        "alike in mm",
        "The patterned cup, the widest, has the largest worst-trial volume error: errors in "
        "height alike across cups give more ml in the widest",
        "patterned 30.5 ml (at a 50 mm fill its three are 4.9 / 5.6 / 5.2 mm)",
        "reproduced: the three worst trials' height errors within 1.5x of each other and the "
        "patterned cup's the most ml; partly: within 2x",
        _alike_in_mm,
    ),
)


def check_all(rows: list[dict]) -> list[tuple[Finding, Verdict]]:
    """Every finding's verdict on a run's rows (those of :func:`read_pours_csv`)."""
    return [(f, f.check(rows)) for f in FINDINGS]


def findings_table(runs: dict[str, list[dict]]) -> str:
    """A markdown table: one row per finding, one column per run (``label -> rows``)."""
    results = {label: check_all(rows) for label, rows in runs.items()}
    head = "| finding | paper | " + " | ".join(runs) + " | criterion |"
    lines = [head, "|" + "---|" * (3 + len(runs))]
    for i, f in enumerate(FINDINGS):
        cells = []
        for label in runs:
            v = results[label][i][1]
            cells.append(f"**{v.verdict}**" + (f": {v.value}" if v.value else ""))
        lines.append(f"| {f.claim} | {f.paper} | " + " | ".join(cells) + f" | {f.criterion} |")
    lines.append("")
    for label in runs:
        verdicts = [v.verdict for _, v in results[label]]
        lines.append(
            f"{label}: {verdicts.count('reproduced')} reproduced, {verdicts.count('partly')} "
            f"partly, {verdicts.count('not')} not, {verdicts.count('n/a')} n/a of "
            f"{len(FINDINGS)}.  "
        )
    return "\n".join(lines)
