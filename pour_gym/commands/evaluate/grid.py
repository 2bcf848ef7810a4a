"""The experiment grid: the paper's six experiments as pours.

A grid (``configs/experiments.yml``, packaged as ``pour_gym/data/experiments.yml``) names per
experiment the value it varies, its conditions and its liquids; list values are drawn per pour
from the grid's fixed seed under the task's rules (:func:`pour_gym.task.feasible`), so a grid
expands to the same pours on every run. A numeric value may also be ``{uniform: [lo, hi]}``:
drawn per pour, continuously in that range (rounded to 0.1), as the paper's pre-fill of
"10-30 mm".

The pours of an experiment are drawn in sets, one per pour index: the k-th pour of every
condition shares the draws of the values it does not vary (volume, target, pre-fill) and the
pour's seed, so two conditions are compared on the same pours (paired draws; a draw that a
condition's cup cannot hold keeps the target and draws a volume that fits). An experiment with
``paired_with: OTHER`` takes those draws from OTHER's k-th pour of the same liquid (the paper's
reference pours: the bottle, cup and pre-filled experiments against the liquids experiment).
``grid_seeds`` > 1 expands the grid once per grid seed (the grid's seed, then the next ones):
independent draws of the whole grid, over which a finding's standard error is taken.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from pour_gym.task import PREFILL_GAP_MM, TASK_KEYS, draw_pair, feasible
from pour_gym.world.catalog import BOTTLES, CUPS, LIQUIDS, get_cup

GRID_FILE = "experiments.yml"
#: The packaged grids by name (``pour-gym evaluate --grid NAME``): ``paper``, the paper's grid
#: (the default), and ``test``, the same experiments at off-grid values with a seed of their own,
#: which no training, tuning or selection code reads (``configs/test_grid.yml``).
GRIDS = {"paper": GRID_FILE, "test": "test_grid.yml"}
#: What an experiment may vary or fix: the task's keys.
VARY_KEYS = TASK_KEYS


@dataclass(frozen=True)
class PourSpec:
    """One pour of the grid."""

    experiment: str
    condition: str
    liquid: str
    bottle: str
    cup: str
    initial_volume_ml: float
    target_height_mm: float
    initial_cup_height_mm: float
    seed: int
    grid_seed: int = 0


def load_grid(path: str | Path | None = None) -> dict:
    """Read and validate an experiment grid: a YAML file, or a packaged grid by its name in
    :data:`GRIDS` (default: the paper's).

    Raises:
        FileNotFoundError: if ``path`` is neither a grid's name nor an existing file.
        ValueError: on a bad grid, naming the valid values.
    """
    name = str(path) if path else "paper"
    if name in GRIDS:
        text = resources.files("pour_gym.data").joinpath(GRIDS[name]).read_text()
    elif Path(name).is_file():
        text = Path(name).read_text()
    else:
        raise FileNotFoundError(
            f"experiment grid {name!r}: no such file; packaged grids: {', '.join(GRIDS)}"
        )
    grid = yaml.safe_load(text)
    if not isinstance(grid, dict):
        raise ValueError(f"experiment grid {path}: not a YAML mapping")
    validate_grid(grid)
    return grid


def _check_value(key: str, value, where: str) -> None:
    catalogs = {"liquid": LIQUIDS, "bottle": BOTTLES, "cup": CUPS}
    if isinstance(value, dict):
        rng = value.get("uniform")
        ok = (
            key not in catalogs
            and set(value) == {"uniform"}
            and isinstance(rng, list)
            and len(rng) == 2
            and all(isinstance(v, (int, float)) and np.isfinite(v) and v >= 0 for v in rng)
            and rng[0] <= rng[1]
        )
        if not ok:
            raise ValueError(
                f"{where}: {key} as a mapping must be {{uniform: [lo, hi]}} with 0 <= lo <= hi, "
                f"got {value!r}"
            )
        return
    values = value if isinstance(value, list) else [value]
    for v in values:
        if key in catalogs:
            if v not in catalogs[key]:
                raise ValueError(
                    f"{where}: unknown {key} {v!r}; valid: {', '.join(sorted(catalogs[key]))}"
                )
        elif not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
            raise ValueError(f"{where}: {key} must be a number >= 0, got {v!r}")


def validate_grid(grid: dict) -> None:
    for k in ("seed", "pours_per_condition", "defaults", "experiments"):
        if k not in grid:
            raise ValueError(f"experiment grid: missing key {k!r}")
    for key, val in grid["defaults"].items():
        if key not in VARY_KEYS:
            raise ValueError(f"defaults: unknown key {key!r}; valid: {', '.join(VARY_KEYS)}")
        _check_value(key, val, "defaults")
    for name, exp in grid["experiments"].items():
        vary = exp.get("vary")
        if vary not in VARY_KEYS:
            raise ValueError(f"experiment {name!r}: vary must be one of {', '.join(VARY_KEYS)}")
        if not exp.get("conditions"):
            raise ValueError(f"experiment {name!r}: conditions must be a non-empty list")
        for c in exp["conditions"]:
            _check_value(vary, c, f"experiment {name!r}")
        for liq in exp.get("liquids", []):
            _check_value("liquid", liq, f"experiment {name!r}")
        ref = exp.get("paired_with")
        if ref is not None and (
            ref not in grid["experiments"] or grid["experiments"][ref].get("paired_with")
        ):
            raise ValueError(
                f"experiment {name!r}: paired_with must name another experiment that is not "
                f"itself paired, got {ref!r}"
            )
        for key, val in exp.get("fixed", {}).items():
            if key not in VARY_KEYS:
                raise ValueError(f"experiment {name!r}: unknown fixed key {key!r}")
            _check_value(key, val, f"experiment {name!r}")


def _draw(rng: np.random.Generator, task: dict) -> dict:
    """Resolve list values under the task's rules (pre-fill first, then volume and target)."""
    pre = _draw_prefill(rng, task["initial_cup_height_mm"])
    vols = task["initial_volume_ml"]
    tgts = task["target_height_mm"]
    pair = draw_pair(
        rng,
        get_cup(task["cup"]),
        vols if isinstance(vols, list) else [vols],
        tgts if isinstance(tgts, list) else [tgts],
        pre,
    )
    if pair is None:
        raise ValueError(f"no volume/target pair fits {task}")
    v, t = pair
    return {**task, "initial_volume_ml": v, "target_height_mm": t, "initial_cup_height_mm": pre}


def _draw_prefill(rng: np.random.Generator, pres, target: float | None = None) -> float:
    """A pre-fill, mm: from a list, or uniform in a range (rounded to 0.1); with ``target``,
    at most ``target - PREFILL_GAP_MM`` (so that a paired pour keeps its target)."""
    if isinstance(pres, dict):
        lo, hi = pres["uniform"]
        if target is not None and lo > 0:
            hi = max(lo, min(hi, target - PREFILL_GAP_MM))
        return round(float(rng.uniform(lo, hi)), 1)
    pres = pres if isinstance(pres, list) else [pres]
    return float(pres[int(rng.integers(len(pres)))])


def _pair(rng: np.random.Generator, task: dict, base: dict) -> dict | None:
    """``task`` (one condition's values) with the draws of ``base`` (the set's first pour, or
    the reference experiment's pour) where they fit: the same volume, target and pre-fill where
    the task draws them (a value it fixes or varies is its own); in a cup that cannot hold the
    volume's margin, the same target with a volume of the task's that fits; a pre-filled
    condition draws its pre-fill below the target. None: nothing fits."""
    cup = get_cup(task["cup"])
    vols, tgts = task["initial_volume_ml"], task["target_height_mm"]
    # A single value is the task's own (fixed, or the condition); a list is drawn: the set's.
    t = base["target_height_mm"] if isinstance(tgts, list) else float(tgts)
    v = base["initial_volume_ml"] if isinstance(vols, list) else float(vols)
    pres = task["initial_cup_height_mm"]
    varied_pre = pres != base.get("_pre_spec", pres)
    pre = _draw_prefill(rng, pres, t) if varied_pre else base["initial_cup_height_mm"]
    if not feasible(cup, v, t, pre):
        if not isinstance(vols, list):
            return None
        fits = [float(x) for x in (vols if isinstance(vols, list) else [vols])
                if feasible(cup, float(x), t, pre)]  # fmt: skip
        if not fits:
            return None
        v = fits[int(rng.integers(len(fits)))]
    return {**task, "initial_volume_ml": v, "target_height_mm": t, "initial_cup_height_mm": pre}


def expand(
    grid: dict,
    experiments: list[str] | None = None,
    pours: int | None = None,
    grid_seeds: int = 1,
):
    """The pours of the chosen experiments (all if None), ``pours`` per condition, for each of
    ``grid_seeds`` grid seeds (the grid's, then the next ones)."""
    names = list(grid["experiments"])
    if experiments is not None:
        unknown = [e for e in experiments if e not in grid["experiments"]]
        if unknown:
            raise ValueError(f"unknown experiment(s) {unknown}; valid: {', '.join(names)}, all")
        names = [n for n in names if n in experiments]
    per = int(grid["pours_per_condition"])
    n_pours = per if pours is None else int(pours)
    if not 1 <= n_pours <= per:
        # More would need more draws per condition, which would change every later pour.
        raise ValueError(
            f"--pours must be in [1, {per}] (the grid's pours_per_condition), got {pours}"
        )
    if int(grid_seeds) < 1:
        raise ValueError(f"--grid-seeds must be >= 1, got {grid_seeds}")
    out = []
    for g in range(int(grid_seeds)):
        specs = _expand_seed(grid, int(grid["seed"]) + g, per)
        out += [s for s in specs if s.experiment in names]
    # Keep the first n_pours of every (grid seed, experiment, liquid, condition) group.
    seen: dict = {}
    kept = []
    for s in out:
        k = (s.grid_seed, s.experiment, s.liquid, s.condition)
        seen[k] = seen.get(k, 0) + 1
        if seen[k] <= n_pours:
            kept.append(s)
    return kept


def _expand_seed(grid: dict, grid_seed: int, per: int) -> list[PourSpec]:
    """Every pour of the grid drawn from one grid seed (see the module docstring)."""
    drawn: dict = {}  # (experiment, liquid) -> the sets' base draws, by pour index
    names = list(grid["experiments"])
    # The experiments others are paired with draw first; the pours are listed in grid order.
    order = sorted(range(len(names)), key=lambda i: "paired_with" in grid["experiments"][names[i]])
    listed: dict = {}
    for idx in order:
        name = names[idx]
        exp = grid["experiments"][name]
        # One generator per experiment, so a subset of experiments draws the same pours.
        rng = np.random.default_rng([grid_seed, idx])
        liquids = [None] if exp["vary"] == "liquid" else exp.get("liquids", ["water"])
        ref_name = exp.get("paired_with")
        rows: dict = {}
        for liq in liquids:
            for k in range(per):
                base = None
                if ref_name is not None:
                    base = drawn.get((ref_name, liq), {}).get(k)
                    if base is None:
                        raise ValueError(
                            f"experiment {name!r}: paired_with {ref_name!r} has no pour {k} of "
                            f"{liq}: it must pour that liquid"
                        )
                for cond in exp["conditions"]:
                    task = {**grid["defaults"], **exp.get("fixed", {}), exp["vary"]: cond}
                    if liq is not None:
                        task["liquid"] = liq
                    t = None if base is None else _pair(rng, task, base)
                    if t is None:
                        t = _draw(rng, task)
                        t["_pre_spec"] = task["initial_cup_height_mm"]
                        t["_seed"] = int(rng.integers(2**31 - 1))
                        if base is None:
                            base = t
                        else:  # nothing of the set fits this condition: a pour of its own
                            t = {**t}
                    else:
                        t["_seed"] = base["_seed"]
                    drawn.setdefault((name, t["liquid"]), {}).setdefault(k, base)
                    label = exp.get("label", str(cond))
                    rows[(t["liquid"], str(cond), k)] = PourSpec(
                        name,
                        label,
                        t["liquid"],
                        t["bottle"],
                        t["cup"],
                        t["initial_volume_ml"],
                        t["target_height_mm"],
                        t["initial_cup_height_mm"],
                        t["_seed"],
                        grid_seed,
                    )
        # Listed by liquid, condition, then pour.
        specs = listed.setdefault(name, [])
        for liq in liquids:
            for cond in exp["conditions"]:
                for key in sorted(
                    r for r in rows if r[1] == str(cond) and (liq is None or r[0] == liq)
                ):
                    specs.append(rows[key])
    return [s for name in names for s in listed[name]]
