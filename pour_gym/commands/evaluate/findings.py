"""The paper's findings (Do & Burgard, Sec. 4), checked against a grid run.

Each finding is the paper's claim in its words, the paper's number where it gives one, and a
criterion that turns the claim into a test of a run's ``pours.csv``. The criteria, restated
here before any run is scored against them (and in docs/fidelity.md):

* **Paired draws.** A finding that compares experiments or conditions compares the same pours:
  the grid draws the k-th pour of every condition with the same volume, target, pre-fill and
  seed, and the bottle, cup and pre-filled experiments take their draws from the liquids
  experiment's pours (``paired_with``; :mod:`pour_gym.commands.evaluate.grid`). Only pours
  whose pair is in the run enter a comparison.
* **Standard errors over grid draws.** Each finding's statistic is computed on each grid seed of
  the run (``pour-gym evaluate --grid-seeds N``; the committed runs use 3) and reported as their
  mean +- standard error (std / sqrt(N)). A part of a finding is ``ok`` when the mean meets the
  claim's form, ``weak`` when it meets the weaker form, and ``open`` when it meets neither but
  lies within two standard errors of the claim's form (the draws cannot decide).
* **Verdicts.** ``reproduced``: every part ok; ``partly``: every part ok or weak, or one part
  ok and none refuted; ``undecided``: no part refuted but one open; ``not``: otherwise;
  ``n/a`` when the run lacks the experiment. With one grid seed the standard error is unknown
  and no part is open.
* **Thresholds** read the paper's words ("minor", "slight", "not very large") as at most about
  one to two millimetres, the size of the paper's own differences; they were set from the
  paper's text, not from any run. "A slight increase" needs at least +0.5 mm, or two standard
  errors above zero.
* **Calibrated, derived.** The opaque liquids' ~2 mm over-pour is the number the loop delay is
  calibrated on (``pour-gym tune --calibrate-latency``): shown, marked ``calibrated``, left out of
  the count. A paper-column number computed from our cup profiles, not printed in the paper, is
  marked "derived".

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
CUPS3 = ("blue", "text", "patterned")
#: Verdicts counted in the summary line, in order.
VERDICTS = ("reproduced", "partly", "undecided", "not", "calibrated", "n/a")

#: A part's test: (mean, standard error or NaN) -> whether it meets the form.
Test = Callable[[float, float], bool]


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


def _paired(a: list[dict], b: list[dict]) -> tuple[list[dict], list[dict]]:
    """The pours of ``a`` and ``b`` that are each other's pair (the same seed: within one grid
    draw the k-th pour of every condition, and of every liquid, shares it)."""
    keys = {r["seed"] for r in a} & {r["seed"] for r in b}
    return [r for r in a if r["seed"] in keys], [r for r in b if r["seed"] in keys]


def _diff(a: list[dict], b: list[dict]) -> float:
    """Mean abs error of ``a`` minus that of ``b``, mm, over their paired pours."""
    pa, pb = _paired(a, b)
    return _mean(pa) - _mean(pb) if pa else float("nan")


def _spread(groups: list[list[dict]]) -> float:
    """Max minus min of the groups' mean abs errors over the pours paired across them, mm."""
    groups = [g for g in groups if g]
    if len(groups) < 2:
        return float("nan")
    keys = set.intersection(*({r["seed"] for r in g} for g in groups))
    means = [_mean([r for r in g if r["seed"] in keys]) for g in groups]
    return max(means) - min(means) if keys else float("nan")


def _between(lo: float, hi: float) -> Test:
    return lambda m, se: lo <= m <= hi


def _at_most(hi: float) -> Test:
    return lambda m, se: m <= hi


def _within(d: float) -> Test:
    return lambda m, se: abs(m) <= d


def _positive(m: float, se: float) -> bool:
    return m > 0


@dataclass(frozen=True)
class Part:
    """One measured part of a finding: its statistic on one grid seed's rows (NaN: the run
    lacks it), how it is shown, and its forms.

    Attributes:
        name: Shown before the value ("" for a single part).
        stat: rows of one grid seed -> float.
        ok: The claim's form. weak: The weaker form (None: none).
        lo, hi: Where the claim's form lies, for the two-standard-error test of ``open``.
        unit: Appended to the value. signed: Shown with its sign (a difference).
    """

    name: str
    stat: Callable[[list[dict]], float]
    ok: Test
    weak: Test | None
    lo: float
    hi: float
    unit: str = " mm"
    signed: bool = False


@dataclass(frozen=True)
class Finding:
    """One claim of the paper and its test.

    Attributes:
        key: Short name.
        claim: The paper's claim, in its words where short.
        paper: The paper's number, or "" where it gives none ("derived" where computed).
        criterion: What ``reproduced`` / ``partly`` mean here.
        parts: The measured parts (see the module docstring for how they combine).
        extra: rows of one grid seed -> (text, whether it holds), a condition that is not a
            number (it must hold on every grid seed for ``reproduced``), or None.
        calibrated: The number a model constant was calibrated on: shown, not counted.
    """

    key: str
    claim: str
    paper: str
    criterion: str
    parts: tuple[Part, ...]
    extra: Callable[[list[dict]], tuple[str, bool]] | None = None
    calibrated: bool = False


@dataclass(frozen=True)
class Verdict:
    value: str
    verdict: str


def _by_seed(rows: list[dict]) -> list[list[dict]]:
    seeds = sorted({int(r.get("grid_seed", 0)) for r in rows})
    return [[r for r in rows if int(r.get("grid_seed", 0)) == g] for g in seeds]


def _grade(part: Part, m: float, se: float) -> str:
    if part.ok(m, se):
        return "ok"
    if part.weak is not None and part.weak(m, se):
        return "weak"
    if np.isfinite(se) and m + 2 * se >= part.lo and m - 2 * se <= part.hi:
        return "open"
    return "refuted"


def check(f: Finding, rows: list[dict]) -> Verdict:
    """A finding's verdict on a run's rows (see the module docstring)."""
    draws = _by_seed(rows)
    texts, grades = [], []
    for p in f.parts:
        vals = np.array([p.stat(d) for d in draws], float)
        if not len(vals) or np.isnan(vals).any():
            return Verdict("", "n/a")
        m = float(vals.mean())
        se = float(vals.std(ddof=1) / np.sqrt(len(vals))) if len(vals) > 1 else float("nan")
        shown = f"{m:+.2f}" if p.signed else f"{m:.2f}"
        if p.unit.startswith(" %"):
            shown = f"{100 * m:.0f}"
            se_txt = f" +- {100 * se:.0f}" if np.isfinite(se) else ""
        else:
            se_txt = f" +- {se:.2f}" if np.isfinite(se) else ""
        texts.append(f"{p.name + ' ' if p.name else ''}{shown}{se_txt}{p.unit}")
        grades.append(_grade(p, m, se))
    holds = True
    if f.extra is not None:
        extras = [f.extra(d) for d in draws]
        holds = all(ok for _, ok in extras)
        texts.append(extras[0][0] + (f" (of {len(draws)} draws: {sum(ok for _, ok in extras)} hold)"
                                      if len(draws) > 1 else ""))  # fmt: skip
    text = ", ".join(texts) + (f"; {len(draws)} draws" if len(draws) > 1 else "")
    if f.calibrated:
        return Verdict(text, "calibrated")
    if all(g == "ok" for g in grades) and holds:
        verdict = "reproduced"
    elif all(g in ("ok", "weak") for g in grades) or ("ok" in grades and "refuted" not in grades):
        verdict = "partly"
    elif "refuted" not in grades:
        verdict = "undecided"
    else:
        verdict = "not"
    return Verdict(text, verdict)


# ---------------------------------------------------------------------- statistics per seed
def _overpour(rows):
    rs = _sel(rows, "liquids")
    return float(np.mean([r["error_mm"] > 0 for r in rs])) if rs else float("nan")


def _opaque_signed(rows):
    return _mean([r for liq in OPAQUE for r in _ref(rows, liq)], "error_mm")


def _worse_mean(rows):
    tr = [r for liq in TRANSPARENT for r in _ref(rows, liq)]
    op = [r for liq in OPAQUE for r in _ref(rows, liq)]
    return _mean(tr) - _mean(op) if tr and op else float("nan")


def _worse_std(rows):
    st = [np.std([r["abs_error_mm"] for r in _ref(rows, q)]) for q in TRANSPARENT if _ref(rows, q)]
    so = [np.std([r["abs_error_mm"] for r in _ref(rows, q)]) for q in OPAQUE if _ref(rows, q)]
    return float(np.mean(st) - np.mean(so)) if st and so else float("nan")


def _alike(group):
    return lambda rows: _spread([_ref(rows, q) for q in group])


def _volume_rise(liq):
    def stat(rows):
        rs = _sel(rows, "initial_volume", liquid=liq)
        return _diff([r for r in rs if r["initial_volume_ml"] == 500.0],
                     [r for r in rs if r["initial_volume_ml"] == 350.0])  # fmt: skip

    return stat


def _target_spread(liq):
    def stat(rows):
        rs = _sel(rows, "target_height", liquid=liq)
        return _spread([[r for r in rs if r["target_height_mm"] == t] for t in (30, 40, 50, 60)])

    return stat


def _vs_ref(experiment, liq):
    return lambda rows: _diff(_sel(rows, experiment, liquid=liq), _ref(rows, liq))


def _cup_spread(liq):
    def stat(rows):
        rs = _sel(rows, "cups", liquid=liq)
        return _spread([_ref(rows, liq)] + [[r for r in rs if r["cup"] == c] for c in CUPS3[1:]])

    return stat


def _small_bottom(rows):
    return _diff(_sel(rows, "cups", liquid="water", cup="text"), _ref(rows, "water"))


def _worst_by_cup(rows, key: str = "worst_ml") -> dict:
    """Per cup: (its worst 10-pour trial's mean abs volume error, ml, or with ``key="mm"`` its
    mean abs height error, mm; that trial's liquid)."""
    return {
        w["cup"]: (w["worst_ml"] if key == "worst_ml" else w["trial"]["mean_abs_mm"],
                   w["trial"]["liquid"])
        for w in summarize(rows)[1]
    }  # fmt: skip


def _worst_ml(cup):
    def stat(rows):
        w = _worst_by_cup(rows)
        return w[cup][0] if cup in w and len(w) == 3 else float("nan")

    return stat


def _worst_water(rows):
    w = _worst_by_cup(rows)
    ok = len(w) == 3 and all(x[1] in TRANSPARENT for x in w.values())
    return ("worst with " + "/".join(w[c][1] for c in CUPS3 if c in w), ok)


def _mm_ratio(rows):
    mm = _worst_by_cup(rows, "mm")
    if len(mm) < 3:
        return float("nan")
    return max(w[0] for w in mm.values()) / max(min(w[0] for w in mm.values()), 1e-9)


def _most_ml(rows):
    ml = _worst_by_cup(rows)
    top = max(ml, key=lambda c: ml[c][0]) if ml else ""
    return (f"most ml: {top}", top == "patterned")


def _pair(name, stat, ok, weak, lo, hi, unit=" mm", signed=False):
    return Part(name, stat, ok, weak, lo, hi, unit, signed)


def _diff_part(name, stat, ok, weak, lo, hi):
    """A part that is a difference, mm (shown with its sign)."""
    return Part(name, stat, ok, weak, lo, hi, " mm", True)


def _both(stat_of, ok, weak, lo, hi, signed=False):
    """Parts for water and milk."""
    return tuple(
        Part(liq, stat_of(liq), ok, weak, lo, hi, " mm", signed) for liq in ("water", "milk")
    )


def _rise_ok(m: float, se: float) -> bool:
    return m <= 3.0 and (m >= 0.5 or (np.isfinite(se) and m >= 2 * se and m > 0))


INF = float("inf")
FINDINGS = (
    Finding(
        "over-pour",
        "In almost all cases the robot over-pours (Sec. 4.1)",
        "almost all",
        "share of the liquids experiment's pours above target: reproduced >= 80 %, partly >= 50 %",
        (Part("", _overpour, _between(0.8, 1.0), _between(0.5, 1.0), 0.8, 1.0, " % above target"),),
    ),
    Finding(
        "opaque delay",
        "The delay of the stop accounts for around 2 mm additional liquid (opaque liquids)",
        "~ +2 mm",
        "calibrated: the loop delay is chosen so that the tuning pours' opaque over-pour is "
        "this (pour-gym tune --calibrate-latency); shown, not counted",
        (_diff_part("", _opaque_signed, _between(1.0, 3.0), _between(0.5, 4.0), 1.0, 3.0),),
        calibrated=True,
    ),
    Finding(
        "transparent worse",
        "Transparent liquids have higher mean errors and standard deviations than opaque ones",
        "",
        "transparent minus opaque (paired pours): reproduced if both the mean abs error and its "
        "std are higher; partly if one is",
        (
            _diff_part("mean", _worse_mean, _positive, None, 0.0, INF),
            _diff_part("std", _worse_std, _positive, None, 0.0, INF),
        ),
    ),
    Finding(
        "transparent alike",
        "Between the three transparent liquids there is not much variation",
        "",
        "spread of their mean abs errors (paired pours): reproduced <= 1 mm, partly <= 2 mm",
        (_pair("spread", _alike(TRANSPARENT), _at_most(1.0), _at_most(2.0), -INF, 1.0),),
    ),
    Finding(
        "opaque alike",
        "... and the same can be said of the two opaque liquids",
        "",
        "spread of their mean abs errors (paired pours): reproduced <= 1 mm, partly <= 2 mm",
        (_pair("spread", _alike(OPAQUE), _at_most(1.0), _at_most(2.0), -INF, 1.0),),
    ),
    Finding(
        "volume rise",
        "A slight increase in mean error as the initial volume increases (500 vs 350 ml)",
        "water +2.4, milk +1.0 mm",
        "mean abs error at 500 minus at 350 ml (paired pours): reproduced if at least +0.5 mm "
        "(or two standard errors above 0) and at most +3 mm for both liquids",
        _both(_volume_rise, _rise_ok, None, 0.5, 3.0, signed=True),
    ),
    Finding(
        "target height",
        "Different target heights do not have a large influence on the error (30-60 mm)",
        "",
        "spread of the mean abs errors over the targets (paired pours): reproduced <= 2 mm for "
        "both liquids, partly <= 4 mm",
        _both(_target_spread, _at_most(2.0), _at_most(4.0), -INF, 2.0),
    ),
    Finding(
        "wide opening",
        "A small increase in mean error for the wide opening bottle",
        "water +0.3, milk +0.2 mm",
        "wide minus small opening (paired pours): reproduced if in [0, 1.5] mm for both "
        "liquids; partly within +-1.5 mm",
        _both(
            lambda liq: _vs_ref("bottle_opening", liq),
            _between(0.0, 1.5),
            _within(1.5),
            0.0,
            1.5,
            signed=True,
        ),
    ),
    Finding(
        "cups alike",
        "The differences in mean error are minor between cups and there is no clear trend",
        "",
        "spread over the three cups (paired pours): reproduced <= 1.5 mm for both liquids, "
        "partly <= 3 mm",
        _both(_cup_spread, _at_most(1.5), _at_most(3.0), -INF, 1.5),
    ),
    Finding(
        "small bottom",
        "A smaller cup bottom (text cup, water: refracted bottom) is not more problematic",
        "",
        "water, text cup minus blue cup (paired pours): reproduced <= +1 mm, partly <= +2 mm",
        (
            _diff_part(
                "text - blue (water)", _small_bottom, _at_most(1.0), _at_most(2.0), -INF, 1.0
            ),
        ),
    ),
    Finding(
        "pre-fill",
        "Only minor differences between an empty and a partly pre-filled cup",
        "",
        "pre-filled minus empty (paired pours: the same volumes and targets): reproduced within "
        "+-1 mm for both liquids, partly +-2 mm",
        _both(
            lambda liq: _vs_ref("prefilled", liq),
            _within(1.0),
            _within(2.0),
            -1.0,
            1.0,
            signed=True,
        ),
    ),
    Finding(
        "worst trials",
        "Each cup's worst 10-pour trial, all while pouring water, is 23.9 / 13.2 / 30.5 ml "
        "(blue / text / patterned), below Schenck & Fox's 38 ml",
        "23.9 / 13.2 / 30.5 ml",
        "reproduced: each cup's worst trial within a factor of 2 of the paper's for that cup, "
        "with a transparent liquid on every draw; partly: all three below 38 ml",
        tuple(
            _pair(
                c,
                _worst_ml(c),
                _between(0.5 * PAPER_WORST_ML[c], 2.0 * PAPER_WORST_ML[c]),
                _at_most(SCHENCK_FOX_ML),
                0.5 * PAPER_WORST_ML[c],
                2.0 * PAPER_WORST_ML[c],
                " ml",
            )
            for c in CUPS3
        ),
        extra=_worst_water,
    ),
    Finding(
        "alike in mm",
        "The patterned cup, the widest, has the largest worst-trial volume error: errors in "
        "height alike across cups give more ml in the widest",
        "patterned 30.5 ml (derived: at a 50 mm fill its three are 4.9 / 5.6 / 5.2 mm in our "
        "cups' profiles)",
        "reproduced: the three worst trials' height errors within 1.5x of each other (largest "
        "over smallest) and the patterned cup's the most ml on every draw; partly: within 2x",
        (Part("largest / smallest", _mm_ratio, _at_most(1.5), _at_most(2.0), -INF, 1.5, "x"),),
        extra=_most_ml,
    ),
)


def check_all(rows: list[dict]) -> list[tuple[Finding, Verdict]]:
    """Every finding's verdict on a run's rows (those of :func:`read_pours_csv`)."""
    return [(f, check(f, rows)) for f in FINDINGS]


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
    counted = [f for f in FINDINGS if not f.calibrated]
    for label in runs:
        verdicts = [v.verdict for f, v in results[label] if not f.calibrated]
        counts = ", ".join(f"{verdicts.count(k)} {k}" for k in (*VERDICTS[:4], "n/a"))
        lines.append(f"{label}: {counts} of {len(counted)} (the calibrated one aside).  ")
    return "\n".join(lines)
