"""The experiment grid: the paper's six experiments as pours.

A grid (``configs/experiments.yml``, packaged as ``pour_gym/data/experiments.yml``) names per
experiment the value it varies, its conditions and its liquids; list values are drawn per pour
from the grid's fixed seed under the task's rules (:func:`pour_gym.task.feasible`), so a grid
expands to the same pours on every run. A numeric value may also be ``{uniform: [lo, hi]}``:
drawn per pour, continuously in that range (rounded to 0.1), as the paper's pre-fill of
"10-30 mm".
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from pour_gym.task import TASK_KEYS, draw_pair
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
        for key, val in exp.get("fixed", {}).items():
            if key not in VARY_KEYS:
                raise ValueError(f"experiment {name!r}: unknown fixed key {key!r}")
            _check_value(key, val, f"experiment {name!r}")


def _draw(rng: np.random.Generator, task: dict) -> dict:
    """Resolve list values under the task's rules (pre-fill first, then volume and target)."""
    pres = task["initial_cup_height_mm"]
    if isinstance(pres, dict):
        pre = round(float(rng.uniform(*pres["uniform"])), 1)
    else:
        pres = pres if isinstance(pres, list) else [pres]
        pre = float(pres[int(rng.integers(len(pres)))])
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


def expand(grid: dict, experiments: list[str] | None = None, pours: int | None = None):
    """The pours of the chosen experiments (all if None), ``pours`` per condition."""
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
    specs: list[PourSpec] = []
    for idx, name in enumerate(grid["experiments"]):
        exp = grid["experiments"][name]
        # One generator per experiment, so a subset of experiments draws the same pours.
        rng = np.random.default_rng([int(grid["seed"]), idx])
        liquids = [None] if exp["vary"] == "liquid" else exp.get("liquids", ["water"])
        for liq in liquids:
            for cond in exp["conditions"]:
                for _ in range(per):
                    task = {**grid["defaults"], **exp.get("fixed", {}), exp["vary"]: cond}
                    if liq is not None:
                        task["liquid"] = liq
                    t = _draw(rng, task)
                    seed = int(rng.integers(2**31 - 1))
                    label = exp.get("label", str(cond))
                    spec = PourSpec(
                        name,
                        label,
                        t["liquid"],
                        t["bottle"],
                        t["cup"],
                        t["initial_volume_ml"],
                        t["target_height_mm"],
                        t["initial_cup_height_mm"],
                        seed,
                    )
                    specs.append(spec)
        if name not in names:
            specs = [s for s in specs if s.experiment != name]
    # Keep the first n_pours of every (experiment, liquid, condition) group.
    seen: dict = {}
    out = []
    for s in specs:
        k = (s.experiment, s.liquid, s.condition)
        seen[k] = seen.get(k, 0) + 1
        if seen[k] <= n_pours:
            out.append(s)
    return out
