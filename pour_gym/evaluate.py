"""``pour-gym evaluate``: rerun the paper's experiments (Sec. 4) with an agent.

Expands the grid of ``configs/experiments.yml`` into pours (random choices from the grid's fixed
seed, so a grid is the same every run), runs them in a process pool with a progress bar, and
writes ``pours.csv``, ``summary.md``, one figure per experiment, ``config.yml`` and
``command.txt`` into the output folder.
"""

from __future__ import annotations

import csv
import multiprocessing as mp
import re
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from pour_gym.containers import BOTTLES, CUPS, get_cup
from pour_gym.liquids import LIQUIDS
from pour_gym.task import RIM_MARGIN_MM, VOLUME_MARGIN_ML

VARY_KEYS = ("liquid", "bottle", "cup", "initial_volume_ml", "target_height_mm",
             "initial_cup_height_mm")  # fmt: skip
#: Worst 10-pour trial per cup in ml, Do & Burgard Sec. 4.7, and Schenck & Fox's mean error.
PAPER_WORST_ML = {"blue": 23.9, "text": 13.2, "patterned": 30.5}
SCHENCK_FOX_ML = 38.0
CSV_COLUMNS = (
    "experiment", "condition", "liquid", "bottle", "cup", "initial_volume_ml",
    "target_height_mm", "initial_cup_height_mm", "seed", "final_true_height_mm",
    "error_mm", "abs_error_mm", "error_ml", "abs_error_ml", "spill_ml", "duration_s",
    "success", "steps", "terminated",
)  # fmt: skip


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


def default_grid_path() -> Path:
    here = Path(__file__).resolve().parent.parent / "configs" / "experiments.yml"
    return here


def load_grid(path: str | Path | None = None) -> dict:
    """Read and validate an experiment grid (raises ValueError naming the valid values)."""
    path = Path(path) if path else default_grid_path()
    grid = yaml.safe_load(Path(path).read_text())
    validate_grid(grid)
    return grid


def _check_value(key: str, value, where: str) -> None:
    catalogs = {"liquid": LIQUIDS, "bottle": BOTTLES, "cup": CUPS}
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
    """Resolve list values under the paper's rules."""
    cup = get_cup(task["cup"])
    pres = task["initial_cup_height_mm"]
    pres = pres if isinstance(pres, list) else [pres]
    vols = task["initial_volume_ml"]
    vols = vols if isinstance(vols, list) else [vols]
    tgts = task["target_height_mm"]
    tgts = tgts if isinstance(tgts, list) else [tgts]
    pre = float(pres[int(rng.integers(len(pres)))])
    gap = 10.0 if pre > 0 else 0.0
    pairs = [
        (float(v), float(t))
        for v in vols
        for t in tgts
        if t >= pre + gap
        and t > pre
        and t <= cup.inner_height * 1e3 - RIM_MARGIN_MM
        and v >= cup.volume_ml(t) - cup.volume_ml(pre) + VOLUME_MARGIN_ML
    ]
    if not pairs:
        raise ValueError(f"no volume/target pair fits {task}")
    v, t = pairs[int(rng.integers(len(pairs)))]
    return {**task, "initial_volume_ml": v, "target_height_mm": t, "initial_cup_height_mm": pre}


def expand(grid: dict, experiments: list[str] | None = None, pours: int | None = None):
    """The pours of the chosen experiments (all if None), ``pours`` per condition."""
    names = list(grid["experiments"])
    if experiments is not None:
        unknown = [e for e in experiments if e not in grid["experiments"]]
        if unknown:
            raise ValueError(f"unknown experiment(s) {unknown}; valid: {', '.join(names)}, all")
        names = [n for n in names if n in experiments]
    n_pours = int(pours or grid["pours_per_condition"])
    specs: list[PourSpec] = []
    for idx, name in enumerate(grid["experiments"]):
        exp = grid["experiments"][name]
        # One generator per experiment, so a subset of experiments draws the same pours.
        rng = np.random.default_rng([int(grid["seed"]), idx])
        liquids = [None] if exp["vary"] == "liquid" else exp.get("liquids", ["water"])
        for liq in liquids:
            for cond in exp["conditions"]:
                for _ in range(int(grid["pours_per_condition"])):
                    task = {**grid["defaults"], **exp.get("fixed", {}), exp["vary"]: cond}
                    if liq is not None:
                        task["liquid"] = liq
                    t = _draw(rng, task)
                    seed = int(rng.integers(2**31 - 1))
                    label = exp.get("label", str(cond))
                    spec = PourSpec(name, label, t["liquid"], t["bottle"], t["cup"],
                                    t["initial_volume_ml"], t["target_height_mm"],
                                    t["initial_cup_height_mm"], seed)  # fmt: skip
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


def make_agent(agent: str):
    """``p-controller[:key=value,...]`` or ``ppo:PATH`` (a stable-baselines3 PPO zip)."""
    if agent == "p-controller" or agent.startswith("p-controller:"):
        from agents.p_controller import PController

        kw = {}
        if ":" in agent:
            for item in agent.split(":", 1)[1].split(","):
                k, v = item.split("=")
                kw[k.strip()] = float(v)
        return PController(**kw)
    if agent.startswith("ppo:"):
        from stable_baselines3 import PPO

        return PPO.load(agent[4:], device="cpu")
    raise ValueError(f"unknown agent {agent!r}; valid: p-controller, ppo:PATH")


def run_pour(spec: PourSpec, agent: str = "p-controller", liquid_model: str = "particles") -> dict:
    """Run one pour to its end and score it against the settled ground truth.

    Args:
        spec: The pour.
        agent: See :func:`make_agent`.
        liquid_model: ``"particles"`` or ``"flow"`` (see :class:`~pour_gym.world.WorldConfig`).
    """
    import gymnasium as gym

    import pour_gym  # noqa: F401  (registers Pour-v0)

    policy = make_agent(agent)
    env = gym.make(
        "Pour-v0",
        liquid=spec.liquid,
        bottle=spec.bottle,
        cup=spec.cup,
        initial_volume_ml=spec.initial_volume_ml,
        target_height_mm=spec.target_height_mm,
        initial_cup_height_mm=spec.initial_cup_height_mm,
        liquid_model=liquid_model,
    )
    obs, info = env.reset(seed=spec.seed)
    state, start = None, np.array([True])
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.array([False])
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
    env.close()
    cup = get_cup(spec.cup)
    final = info["true_height_mm"]
    err = final - spec.target_height_mm
    err_ml = float(cup.volume_ml(final) - cup.volume_ml(spec.target_height_mm))
    return {
        **asdict(spec),
        "final_true_height_mm": round(final, 4),
        "error_mm": round(err, 4),
        "abs_error_mm": round(abs(err), 4),
        "error_ml": round(err_ml, 4),
        "abs_error_ml": round(abs(err_ml), 4),
        "spill_ml": round(info["spilled_ml"], 4),
        "duration_s": round(steps * 0.1, 2),
        "success": bool(info["is_success"]),
        "steps": steps,
        "terminated": bool(terminated),
    }


def _worker(args):
    return run_pour(*args)


def _spec_key(row) -> tuple:
    return tuple(str(row[k]) for k in ("experiment", "condition", "liquid", "seed"))


def read_pours_csv(path: Path) -> list[dict]:
    """Rows of a ``pours.csv`` (or of an interrupted run's ``pours.partial.csv``), parsed."""
    if not path.exists():
        return []
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            for k, v in r.items():
                if k in ("experiment", "condition", "liquid", "bottle", "cup"):
                    continue
                r[k] = v == "True" if v in ("True", "False") else float(v)
            r["seed"], r["steps"] = int(r["seed"]), int(r["steps"])
            rows.append(r)
    return rows


def run_grid(specs: list[PourSpec], agent: str, workers: int, partial: Path | None = None,
             liquid_model: str = "particles") -> list[dict]:  # fmt: skip
    """Run the pours; each finished row is appended to ``partial`` at once, so nothing is lost.

    Rows already in ``partial`` (from an interrupted run of the same grid) are not rerun.
    Returns the rows in the order of ``specs``.
    """
    from tqdm import tqdm

    done = {_spec_key(r): r for r in read_pours_csv(partial)} if partial else {}
    jobs = [(s, agent, liquid_model) for s in specs if _spec_key(asdict(s)) not in done]
    fh = None
    if partial is not None:
        partial.parent.mkdir(parents=True, exist_ok=True)
        fresh = not partial.exists()
        fh = open(partial, "a", newline="")  # closed in the finally below
        writer = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        if fresh:
            writer.writeheader()
    bar = tqdm(total=len(specs), initial=len(specs) - len(jobs), desc="pours", unit="pour")

    def record(row):
        done[_spec_key(row)] = row
        if fh is not None:
            writer.writerow({k: row[k] for k in CSV_COLUMNS})
            fh.flush()
        bar.update()

    try:
        if workers <= 1:
            for j in jobs:
                record(_worker(j))
        elif jobs:
            with mp.get_context("spawn").Pool(workers) as pool:
                # Unordered: pours differ several-fold in length, keep both cores busy.
                for row in pool.imap_unordered(_worker, jobs):
                    record(row)
    finally:
        bar.close()
        if fh is not None:
            fh.close()
    return [done[_spec_key(asdict(s))] for s in specs]


def summarize(rows: list[dict]) -> tuple[list[dict], list[dict]]:
    """Per-condition statistics, and the per-cup worst 10-pour trial in ml."""
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["experiment"], r["liquid"], r["condition"]), []).append(r)
    table = []
    for (exp, liq, cond), rs in groups.items():
        e = np.array([r["abs_error_mm"] for r in rs])
        table.append({
            "experiment": exp, "liquid": liq, "condition": cond, "n": len(rs),
            "mean_abs_mm": float(e.mean()), "std_mm": float(e.std()), "max_mm": float(e.max()),
            "mean_signed_mm": float(np.mean([r["error_mm"] for r in rs])),
            "mean_abs_ml": float(np.mean([r["abs_error_ml"] for r in rs])),
            "spill_ml": float(np.mean([r["spill_ml"] for r in rs])),
            "time_s": float(np.mean([r["duration_s"] for r in rs])),
            "success": float(np.mean([r["success"] for r in rs])),
            "cup": rs[0]["cup"],
        })  # fmt: skip
    worst = []
    for cup in CUPS:
        cands = [t for t in table if t["cup"] == cup]
        if cands:
            w = max(cands, key=lambda t: t["mean_abs_ml"])
            worst.append({"cup": cup, "worst_ml": w["mean_abs_ml"], "trial": w,
                          "paper_ml": PAPER_WORST_ML[cup]})  # fmt: skip
    return table, worst


def write_outputs(out: Path, rows, config: dict, command: str, wall_s: float) -> str:
    """Write ``pours.csv``, the report (:func:`write_report`), ``config.yml``, ``command.txt``."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "pours.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in CSV_COLUMNS})
    config = {**config, "wall_s": round(wall_s, 1)}
    (out / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    (out / "command.txt").write_text(command + "\n")
    return write_report(out, rows, config, command, wall_s)


def write_report(out: Path, rows, config: dict, command: str, wall_s: float | None) -> str:
    """Write ``summary.md`` and the figures for ``rows``; return the summary text."""
    table, worst = summarize(rows)
    args = config.get("args", {})
    wall = "unknown" if wall_s is None else f"{wall_s / 60:.1f} min"
    lines = [
        "# pour_gym evaluation",
        "",
        f"Command: `{command}`  ",
        f"Liquid model: {args.get('liquid_model', 'particles')}, agent: "
        f"{args.get('agent', '?')}, workers: {args.get('workers', '?')}.  ",
        f"Pours: {len(rows)}, wall time {wall}"
        + (" (the last invocation; the run was resumed)." if args.get("resume") else "."),
        "",
        "| experiment | liquid | condition | n | mean abs err mm | std mm | max mm | "
        "mean signed mm | spill ml | time s | success |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in table:
        lines.append(
            f"| {t['experiment']} | {t['liquid']} | {t['condition']} | {t['n']} | "
            f"{t['mean_abs_mm']:.2f} | {t['std_mm']:.2f} | {t['max_mm']:.2f} | "
            f"{t['mean_signed_mm']:+.2f} | {t['spill_ml']:.2f} | {t['time_s']:.1f} | "
            f"{100 * t['success']:.0f} % |"
        )
    lines += ["", "Worst trial per cup, mean abs volume error (paper: Do & Burgard Sec. 4.7; "
              f"Schenck & Fox: {SCHENCK_FOX_ML:.0f} ml)", "",
              "| cup | worst trial | sim ml | paper ml |", "|---|---|---|---|"]  # fmt: skip
    for w in worst:
        tr = w["trial"]
        lines.append(f"| {w['cup']} | {tr['experiment']}/{tr['liquid']}/{tr['condition']} | "
                     f"{w['worst_ml']:.1f} | {w['paper_ml']:.1f} |")  # fmt: skip
    text = "\n".join(lines)
    (out / "summary.md").write_text(text + "\n")
    _figures(out, table)
    return text


def report(out: str | Path) -> str:
    """Rebuild ``summary.md`` and the figures of a finished run from its ``pours.csv``.

    Raises:
        FileNotFoundError: if ``out`` holds no ``pours.csv``.
    """
    out = Path(out)
    path = out / "pours.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: give the --out folder of a finished run")
    rows = read_pours_csv(path)
    cfg_path, cmd_path = out / "config.yml", out / "command.txt"
    config = yaml.safe_load(cfg_path.read_text()) if cfg_path.exists() else {}
    command = cmd_path.read_text().strip() if cmd_path.exists() else "unknown"
    wall = config.get("wall_s")
    if wall is None and (out / "summary.md").exists():
        # Runs written before config.yml kept the wall time: take it from their summary.
        m = re.search(r"wall time ([0-9.]+) min", (out / "summary.md").read_text())
        wall = float(m.group(1)) * 60 if m else None
    return write_report(out, rows, config, command, wall)


def compare(a: str | Path, b: str | Path) -> str:
    """Side-by-side per-condition table of two finished runs (e.g. particles vs flow).

    Raises:
        FileNotFoundError: if either folder holds no ``pours.csv``.
    """
    tables = []
    for d in (a, b):
        path = Path(d) / "pours.csv"
        if not path.exists():
            raise FileNotFoundError(f"{path} not found: give the --out folder of a finished run")
        tables.append({(t["experiment"], t["liquid"], t["condition"]): t
                       for t in summarize(read_pours_csv(path))[0]})  # fmt: skip
    ta, tb = tables
    lines = [
        f"A: {a}  ",
        f"B: {b}",
        "",
        "| experiment | liquid | condition | n A/B | mean abs mm A | B | mean signed mm A | B |",
        "|---|---|---|---|---|---|---|---|",
    ]
    both = [k for k in ta if k in tb]
    for k in both:
        x, y = ta[k], tb[k]
        lines.append(f"| {k[0]} | {k[1]} | {k[2]} | {x['n']}/{y['n']} | {x['mean_abs_mm']:.2f} | "
                     f"{y['mean_abs_mm']:.2f} | {x['mean_signed_mm']:+.2f} | "
                     f"{y['mean_signed_mm']:+.2f} |")  # fmt: skip
    if both:
        ea = np.array([ta[k]["mean_abs_mm"] for k in both])
        eb = np.array([tb[k]["mean_abs_mm"] for k in both])
        sa = np.array([ta[k]["mean_signed_mm"] for k in both])
        sb = np.array([tb[k]["mean_signed_mm"] for k in both])
        corr = np.corrcoef(ea, eb)[0, 1] if len(both) > 2 else float("nan")
        lines += ["", f"{len(both)} conditions in both; mean abs error A {ea.mean():.2f} mm, "
                  f"B {eb.mean():.2f} mm; mean signed A {sa.mean():+.2f}, B {sb.mean():+.2f} mm; "
                  f"correlation of the per-condition mean abs errors {corr:.2f}."]  # fmt: skip
    return "\n".join(lines)


def _bars(ax, rows: list[dict], exp: str) -> None:
    conds = list(dict.fromkeys(t["condition"] for t in rows))
    liqs = list(dict.fromkeys(t["liquid"] for t in rows))
    # An experiment that varies the liquid has one bar per condition: no groups.
    single = all(sum(t["condition"] == c for t in rows) == 1 for c in conds)
    width = 0.7 if single else 0.8 / len(liqs)
    for j, liq in enumerate(liqs):
        for i, c in enumerate(conds):
            t = next((t for t in rows if t["liquid"] == liq and t["condition"] == c), None)
            if t is None:
                continue
            x = i if single else i + (j - (len(liqs) - 1) / 2) * width
            ax.bar(x, t["mean_abs_mm"], width * 0.9, yerr=t["std_mm"], capsize=3,
                   color=f"C{j}", label=None if single or i else liq)  # fmt: skip
            ax.plot(x, t["max_mm"], "kx")
    ax.set_xticks(range(len(conds)), [c.replace("_", " ") for c in conds], fontsize=8)
    ax.set_ylabel("abs. error [mm]")
    if not single:
        ax.legend(fontsize=7)


def _figures(out: Path, table: list[dict]) -> None:
    """One figure per experiment in the paper's style, and all of them in ``fig_all.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    exps = list(dict.fromkeys(t["experiment"] for t in table))
    for exp in exps:
        rows = [t for t in table if t["experiment"] == exp]
        n = len({t["condition"] for t in rows}) * len({t["liquid"] for t in rows})
        fig, ax = plt.subplots(figsize=(max(4, 1.2 * n), 3.2))
        _bars(ax, rows, exp)
        ax.set_title(f"{exp} (bars: mean, whiskers: std, x: max)")
        fig.tight_layout()
        fig.savefig(out / f"fig_{exp}.png", dpi=110)
        plt.close(fig)
    if len(exps) > 1:
        cols = 3
        nrow = -(-len(exps) // cols)
        fig, axes = plt.subplots(nrow, cols, figsize=(13, 3.3 * nrow), sharey=True,
                                 squeeze=False)  # fmt: skip
        for ax, exp in zip(axes.ravel(), exps, strict=False):
            _bars(ax, [t for t in table if t["experiment"] == exp], exp)
            ax.set_title(exp)
        for ax in axes.ravel()[len(exps) :]:
            ax.set_visible(False)
        fig.suptitle("abs. height error per condition (bars: mean, whiskers: std, x: max)")
        fig.tight_layout()
        fig.savefig(out / "fig_all.png", dpi=110)
        plt.close(fig)


def main(agent: str, experiment: str, pours: int | None, workers: int, out: str,
         grid_path: str | None = None, resume: bool = False,
         liquid_model: str = "particles") -> list[dict]:  # fmt: skip
    """Run an evaluation and write its outputs into ``out`` (see the module docstring).

    Args:
        agent: ``p-controller[:k=v,...]`` or ``ppo:PATH``.
        experiment: experiment name(s), comma-separated, or ``all``.
        pours: pours per condition (None: the grid's).
        workers: processes.
        out: output folder.
        grid_path: experiment grid YAML (None: ``configs/experiments.yml``).
        resume: finish an interrupted run in ``out`` (its ``pours.partial.csv``).
        liquid_model: ``"particles"`` or ``"flow"``.
    """
    from pour_gym.world import LIQUID_MODELS

    if liquid_model not in LIQUID_MODELS:
        raise ValueError(
            f"unknown liquid model {liquid_model!r}; valid: {', '.join(LIQUID_MODELS)}"
        )
    grid = load_grid(grid_path)
    exps = None if experiment == "all" else [e.strip() for e in experiment.split(",")]
    specs = expand(grid, exps, pours)
    make_agent(agent)  # fail early on a bad agent
    partial = Path(out) / "pours.partial.csv"
    if partial.exists() and not resume:
        raise FileExistsError(
            f"{partial} holds rows of an unfinished run: pass --resume to finish it, "
            "or choose another --out"
        )
    t0 = time.perf_counter()
    rows = run_grid(specs, agent, workers, partial, liquid_model)
    wall = time.perf_counter() - t0
    command = " ".join(["pour-gym", *sys.argv[1:]]) if sys.argv[1:] else "pour-gym evaluate"
    config = {"grid": grid, "args": {"agent": agent, "experiment": experiment, "pours": pours,
                                     "workers": workers, "out": out, "liquid_model": liquid_model,
                                     "resume": resume}}  # fmt: skip
    text = write_outputs(Path(out), rows, config, command, wall)
    partial.unlink()
    print(text)
    return rows
