"""``pour-gym benchmark``: standard algorithms trained from scratch on Pour-v1, several seeds
each, scored on held-out tasks.

Each (algorithm, seed) is one ``pour-gym train`` run (:func:`agents.training.train`) of
``CONFIGS/ALGO.yml`` at the benchmark's budget, in ``OUT/ALGO/seed_N/``, with its own
periodic evaluation on the held-out tasks (:func:`agents.training.heldout_tasks`: off the
paper's grid, none a tuning pour). The score of a run is its final policy's row (no checkpoint
is chosen, so the held-out tasks play no part in the result). The paper's controller and the
best shipped controller are scored on the same tasks, as references.

Writes into ``OUT``: ``benchmark.yml`` (the settings and the command), ``runs.csv`` (one row per
run), ``references.csv``, each run's ``final_tasks.csv`` (its final policy on each held-out
task) and ``references_tasks.csv``, ``benchmark.md`` (the table: mean and standard deviation
over seeds, then mean, median and IQM pooled over seeds and tasks with 95 % bootstrap
intervals, :mod:`pour_gym.commands.benchmark_stats`)
and ``learning_curves.png`` (held-out error and success over timesteps, the seeds' mean with
their range as a band). An interrupted benchmark resumes: finished runs are kept, a run with a
checkpoint continues from it, and a resume with other settings is refused.
"""

from __future__ import annotations

import csv
import shutil
import sys
from pathlib import Path

import numpy as np
import yaml

from agents.training.config import ALGOS  # in the table's order

#: The controllers scored on the same held-out tasks: the paper's and the best shipped one.
REFERENCES = ("p-controller", "p-controller-lead")
#: The settings a resume must match.
SETTINGS = ("algos", "seeds", "timesteps", "eval_tasks", "liquid_model", "configs")
RUN_COLUMNS = (
    "algo",
    "seed",
    "timesteps",
    "wall_s",
    "eval_mean_abs_error_mm",
    "eval_success_rate",
    "eval_spill_ml",
    "eval_pour_time_s",
)
#: The table's metrics: (column, header, format).
METRICS = (
    ("eval_mean_abs_error_mm", "mean abs err mm", "{:.2f}"),
    ("eval_success_rate", "success", "{:.0%}"),
    ("eval_spill_ml", "spill ml", "{:.2f}"),
    ("eval_pour_time_s", "pour time s", "{:.1f}"),
    ("wall_s", "wall time min", "{:.1f}"),
)


def parse_algos(text: str) -> tuple[str, ...]:
    """A comma-separated list of algorithms (or ``all``).

    Raises:
        ValueError: on an unknown name, naming the valid ones.
    """
    names = ALGOS if text == "all" else tuple(a.strip() for a in text.split(",") if a.strip())
    bad = [a for a in names if a not in ALGOS]
    if bad or not names:
        raise ValueError(f"unknown algo {', '.join(bad) or text!r}; valid: {', '.join(ALGOS)}, all")
    return names


def _final_row(run: Path) -> dict | None:
    """The last evaluation row of a finished run (``model.zip`` written), else None."""
    progress = run / "progress.csv"
    if not (run / "model.zip").is_file() or not progress.is_file():
        return None
    with open(progress, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return rows[-1] if rows else None


def _settings(out: Path, settings: dict, resume: bool) -> None:
    """Write ``benchmark.yml``, or check a resumed benchmark's own.

    Raises:
        FileExistsError: if ``out`` holds another benchmark and ``resume`` is not set.
        ValueError: if a resumed benchmark was started with other settings.
    """
    path = out / "benchmark.yml"
    if path.is_file():
        if not resume:
            raise FileExistsError(
                f"{out} holds a benchmark: pass --resume to finish it, or choose another --out"
            )
        old = yaml.safe_load(path.read_text()) or {}
        diff = [k for k in SETTINGS if old.get(k) != settings[k]]
        if diff:
            raise ValueError(
                f"--resume: {out} was started with other {', '.join(diff)} "
                f"({', '.join(f'{k}={old.get(k)}' for k in diff)})"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    command = " ".join(["pour-gym", *sys.argv[1:]]) if sys.argv[1:] else "pour-gym benchmark"
    path.write_text(yaml.safe_dump({**settings, "command": command}, sort_keys=False))


def _train_one(job: tuple) -> tuple[str, int]:
    """One run (a fresh process): new, or continued from its latest checkpoint; its output goes
    to ``seed_N.log`` beside its folder."""
    algo, seed, timesteps, eval_tasks, liquid_model, config, run = job
    import contextlib

    import torch

    from agents.training import heldout_tasks, train

    torch.set_num_threads(1)  # one core per run: the runs are the parallelism
    run = Path(run)
    resume = (run / "checkpoints" / "latest.json").is_file()
    if not resume and run.exists():
        shutil.rmtree(run)  # started, no checkpoint yet: nothing to keep
    (run / "final_tasks.csv").unlink(missing_ok=True)  # scored again once trained
    run.parent.mkdir(parents=True, exist_ok=True)
    with open(run.parent / f"{run.name}.log", "a") as log, contextlib.redirect_stdout(log):
        train(
            config,
            run,
            timesteps=timesteps,
            workers=1,
            seed=seed,
            liquid_model=liquid_model,
            resume=resume,
            algo=algo,
            eval_tasks=heldout_tasks(eval_tasks),
            progress=False,
        )
    return algo, seed


TASK_COLUMNS = ("abs_error_mm", "spill_ml", "success", "pour_time_s")


def _write_rows(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def final_tasks(run: Path, algo: str, eval_tasks: int, liquid_model: str) -> list[dict]:
    """The run's final policy (``model.zip``, no checkpoint chosen) on each held-out task, in
    the env its run trained in (its ``config.yml``'s env arguments): ``final_tasks.csv``, kept
    once written."""
    path = run / "final_tasks.csv"
    if path.is_file():
        return _read_rows(path)
    from agents.loader import load_model
    from agents.training import evaluate_policy_on_tasks, heldout_tasks

    used = yaml.safe_load((run / "config.yml").read_text()) or {}
    env_kwargs = dict((used.get("hyperparams") or {}).get("env_kwargs") or {})
    env_kwargs.pop("liquid_model", None)
    model, vecnorm, _ = load_model(run / "model.zip", algo)
    res = evaluate_policy_on_tasks(
        model, vecnorm, liquid_model, env_kwargs, heldout_tasks(eval_tasks), per_task=True
    )
    _write_rows(path, res["tasks"])
    return res["tasks"]


def _reference_tasks(out: Path, eval_tasks: int, liquid_model: str) -> dict[str, list[dict]]:
    """The reference controllers on each held-out task (``references_tasks.csv``)."""
    path = out / "references_tasks.csv"
    if path.is_file():
        rows = []
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
        return {
            name: [{k: float(r[k]) for k in TASK_COLUMNS} for r in rows if r["agent"] == name]
            for name in REFERENCES
        }
    from agents.loader import load_agent
    from agents.training import evaluate_policy_on_tasks, heldout_tasks

    found, rows = {}, []
    for name in REFERENCES:
        res = evaluate_policy_on_tasks(
            load_agent(name), None, liquid_model, {}, heldout_tasks(eval_tasks), per_task=True
        )
        found[name] = res["tasks"]
        rows += [{"agent": name, **t} for t in res["tasks"]]
    _write_rows(path, rows)
    return found


def write_interval_table(
    out: Path, settings: dict, algos, seeds: int, references: dict[str, list[dict]]
) -> str:
    """The final policies' table with intervals (``benchmark_intervals.md``): per algorithm the
    mean, median and IQM of the per-pour abs error over seeds and tasks with 95 % bootstrap
    intervals, success, spill, pour time, when each seed first beat the paper's controller on
    the held-out evaluations (steps and wall time), steps/s and the machine; the reference
    controllers on the same tasks."""
    from pour_gym.commands.bench_record import machine
    from pour_gym.commands.benchmark_stats import STATISTICS, bootstrap_ci, first_beat

    paper = references["p-controller"]
    ref_err = float(np.mean([t["abs_error_mm"] for t in paper]))
    ref_succ = float(np.mean([t["success"] for t in paper]))
    m = machine()
    lines = [
        "## Final policies, pooled over seeds and tasks",
        "",
        f"Per-pour abs error (mm) of each run's final policy on the {settings['eval_tasks']} "
        "held-out tasks, pooled over its seeds; [95 % bootstrap interval over seeds and tasks]. "
        "Beat: the first held-out evaluation of a seed with a lower mean error than the "
        f"paper's controller ({ref_err:.2f} mm) and no lower success ({ref_succ:.0%}): median "
        f"over the seeds that did (k/n did). Machine: {m['cpu']}, {m['cores']} cores, one core "
        "per run.",
        "",
        "| agent | seeds | "
        + " | ".join(f"{k} err mm" for k in STATISTICS)
        + " | success | spill ml | pour time s | beat at steps (k/n) | beat at wall min "
        "| steps/s |",
        "|" + "---|" * (len(STATISTICS) + 8),
    ]
    for algo in algos:
        runs = [out / algo / f"seed_{k}" for k in range(seeds)]
        tasks = [final_tasks(r, algo, settings["eval_tasks"], settings["liquid_model"])
                 for r in runs]  # fmt: skip
        errs = [np.array([t["abs_error_mm"] for t in ts]) for ts in tasks]
        cells = []
        for stat in STATISTICS.values():
            v, lo, hi = bootstrap_ci(errs, stat)
            cells.append(f"{v:.2f} [{lo:.2f}, {hi:.2f}]")
        pooled = [t for ts in tasks for t in ts]
        beats, speeds = [], []
        for r in runs:
            with open(r / "progress.csv", newline="") as fh:
                prog = list(csv.DictReader(fh))
            col = {k: [float(p[k]) for p in prog] for k in prog[0]}
            beats.append(first_beat(col["timesteps"], col["wall_s"],
                                    col["eval_mean_abs_error_mm"], col["eval_success_rate"],
                                    ref_err, ref_succ))  # fmt: skip
            speeds.append(col["timesteps"][-1] / max(col["wall_s"][-1], 1e-9))
        did = [b for b in beats if b[0] is not None]
        at_steps = (
            f"{np.median([b[0] for b in did]):.0f} ({len(did)}/{seeds})"
            if did
            else (f"never (0/{seeds})")
        )
        at_wall = f"{np.median([b[1] for b in did]) / 60:.1f}" if did else "-"
        cells += [
            f"{np.mean([t['success'] for t in pooled]):.0%}",
            f"{np.mean([t['spill_ml'] for t in pooled]):.2f}",
            f"{np.mean([t['pour_time_s'] for t in pooled]):.1f}",
            at_steps,
            at_wall,
            f"{np.mean(speeds):.0f}",
        ]
        lines.append(f"| {algo} | {seeds} | " + " | ".join(cells) + " |")
    for name, ts in references.items():
        errs = [np.array([t["abs_error_mm"] for t in ts])]
        cells = []
        for stat in STATISTICS.values():
            v, lo, hi = bootstrap_ci(errs, stat)
            cells.append(f"{v:.2f} [{lo:.2f}, {hi:.2f}]")
        cells += [
            f"{np.mean([t['success'] for t in ts]):.0%}",
            f"{np.mean([t['spill_ml'] for t in ts]):.2f}",
            f"{np.mean([t['pour_time_s'] for t in ts]):.1f}",
            "-",
            "-",
            "-",
        ]
        lines.append(f"| {name} (reference) | - | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    (out / "benchmark_intervals.md").write_text(text)
    return text


def _references(out: Path, eval_tasks: int, liquid_model: str) -> list[dict]:
    """The reference controllers on the benchmark's held-out tasks (``references.csv``, kept
    once written)."""
    path = out / "references.csv"
    if path.is_file():
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))
    from agents.loader import load_agent
    from agents.training import evaluate_policy_on_tasks, heldout_tasks

    rows = []
    for name in REFERENCES:
        res = evaluate_policy_on_tasks(
            load_agent(name), None, liquid_model, {}, heldout_tasks(eval_tasks)
        )
        rows.append({"agent": name, **res})
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return rows


def _curves(run: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A run's evaluations: timesteps, held-out mean abs error (mm), success (fraction), the
    run's wall time at each (s)."""
    with open(run / "progress.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([int(r["timesteps"]) for r in rows])
    err = np.array([float(r["eval_mean_abs_error_mm"]) for r in rows])
    succ = np.array([float(r["eval_success_rate"]) for r in rows])
    wall = np.array([float(r["wall_s"]) for r in rows])
    return t, err, succ, wall


def plot_curves(out: Path, algos, seeds: int, references: list[dict]) -> Path:
    """``learning_curves.png``: per algorithm the seeds' mean held-out error and success over
    timesteps, their range as a band (the seeds' evaluations fall at the same timesteps; each
    curve is cut to the shortest seed's), and each seed's held-out error over its wall time;
    the reference controllers as dashed lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_e, ax_s, ax_w) = plt.subplots(1, 3, figsize=(14, 3.8))
    for i, algo in enumerate(algos):
        curves = [_curves(out / algo / f"seed_{s}") for s in range(seeds)]
        n = min(len(c[0]) for c in curves)
        t = curves[0][0][:n]
        for ax, k, scale in ((ax_e, 1, 1.0), (ax_s, 2, 100.0)):
            y = scale * np.array([c[k][:n] for c in curves])
            ax.plot(t, y.mean(axis=0), "-", color=f"C{i}", label=algo)
            ax.fill_between(t, y.min(axis=0), y.max(axis=0), color=f"C{i}", alpha=0.2)
        for c in curves:  # each seed's own wall time
            ax_w.plot(c[3] / 60.0, c[1], "-", color=f"C{i}", lw=1, alpha=0.8)
    for j, ref in enumerate(references):
        style = dict(color="k", ls=("--", ":")[j % 2], lw=1)
        ax_e.axhline(float(ref["eval_mean_abs_error_mm"]), label=ref["agent"], **style)
        ax_s.axhline(100 * float(ref["eval_success_rate"]), **style)
        ax_w.axhline(float(ref["eval_mean_abs_error_mm"]), **style)
    for ax in (ax_e, ax_w):
        ax.set_yscale("log")
        ax.set_ylabel("held-out mean abs error [mm]")
    ax_s.set_ylabel("held-out success [%]")
    ax_s.set_ylim(-5, 105)
    for ax in (ax_e, ax_s):
        ax.set_xlabel("timesteps")
    ax_w.set_xlabel("wall time [min] (each seed)")
    ax_e.legend(fontsize=8)
    fig.suptitle(f"Pour-v1 from scratch: mean of {seeds} seeds, band = their range")
    fig.tight_layout()
    path = out / "learning_curves.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_table(out: Path, settings: dict, rows: list[dict], references: list[dict]) -> Path:
    """``benchmark.md``: per algorithm the mean ± standard deviation over seeds of each metric,
    then the references on the same tasks."""
    from agents.training.config import load_config

    head = "| agent | seeds | " + " | ".join(h for _, h, _ in METRICS) + " |"
    used = {a: load_config(Path(settings["configs"]) / f"{a}.yml") for a in settings["algos"]}
    envs = ", ".join(f"{a} {int(c['n_envs'])}" for a, c in used.items())
    rungs = sorted({(c.get("env_kwargs") or {}).get("obs_mode", "camera") for c in used.values()})
    lines = [
        "# Pour-v1 benchmark: standard algorithms from scratch",
        "",
        f"Command: `{settings.get('command', 'pour-gym benchmark')}`  ",
        f"Budget: {settings['timesteps']} timesteps per run, {settings['seeds']} seeds, envs per "
        f"run: {envs}; {settings['liquid_model']} liquid; configs in `{settings['configs']}/`; "
        f"observation rung: {', '.join(rungs)} (the references act on the camera's).  ",
        f"Scored: each run's final policy (deterministic) on {settings['eval_tasks']} held-out "
        "tasks (off the paper's grid, none a tuning pour); mean ± std over seeds. Wall time: "
        "the run's, its periodic evaluations included.",
        "",
        head,
        "|" + "---|" * (len(METRICS) + 2),
    ]
    for algo in settings["algos"]:
        mine = [r for r in rows if r["algo"] == algo]
        cells = []
        for key, _, fmt in METRICS:
            v = np.array([float(r[key]) for r in mine])
            if key == "wall_s":
                v = v / 60.0
            cells.append(f"{fmt.format(v.mean())} ± {fmt.format(v.std())}")
        lines.append(f"| {algo} | {len(mine)} | " + " | ".join(cells) + " |")
    for ref in references:
        cells = [fmt.format(float(ref[k])) if k in ref else "-" for k, _, fmt in METRICS]
        lines.append(f"| {ref['agent']} (reference) | - | " + " | ".join(cells) + " |")
    lines += ["", "![learning curves](learning_curves.png)", ""]
    path = out / "benchmark.md"
    path.write_text("\n".join(lines))
    return path


def benchmark(
    out: str | Path,
    algos=ALGOS,
    seeds: int = 3,
    timesteps: int = 50_000,
    eval_tasks: int = 16,
    liquid_model: str = "flow",
    configs: str | Path = "configs/benchmark",
    workers: int = 1,
    resume: bool = False,
    progress: bool = True,
) -> Path:
    """Train every (algorithm, seed) and write the table and the curves; returns the table.

    Args:
        out: The benchmark's folder.
        algos: Algorithms of :data:`ALGOS`.
        seeds: Seeds per algorithm (0 to ``seeds - 1``).
        timesteps: Budget of each run, env steps.
        eval_tasks: Held-out tasks each run is scored on.
        liquid_model: ``flow`` or ``particles``.
        configs: Folder of the rl-zoo3 files, ``ALGO.yml`` each.
        workers: Runs in parallel (one process and one core each).
        resume: Finish the benchmark in ``out``.
        progress: Show a progress bar over the runs.

    Raises:
        ValueError: on bad settings or a resume with other settings.
        FileNotFoundError: if an algorithm's config is missing.
        FileExistsError: if ``out`` holds a benchmark and ``resume`` is not set.
    """
    import multiprocessing as mp

    from tqdm import tqdm

    from agents.training import heldout_tasks
    from agents.training.config import algo_class, load_config
    from pour_gym.sim.world import LIQUID_MODELS

    algos = tuple(algos)
    parse_algos(",".join(algos))
    if liquid_model not in LIQUID_MODELS:
        raise ValueError(
            f"unknown liquid model {liquid_model!r}; valid: {', '.join(LIQUID_MODELS)}"
        )
    for name, v in (("--seeds", seeds), ("--timesteps", timesteps), ("--workers", workers)):
        if int(v) < 1:
            raise ValueError(f"{name} must be >= 1, got {v}")
    heldout_tasks(eval_tasks)  # its range checked
    configs, out = Path(configs), Path(out)
    for algo in algos:
        algo_class(algo)  # sb3-contrib missing: one line
        load_config(configs / f"{algo}.yml")
    settings = {
        "algos": list(algos),
        "seeds": int(seeds),
        "timesteps": int(timesteps),
        "eval_tasks": int(eval_tasks),
        "liquid_model": liquid_model,
        "configs": str(configs),
    }
    _settings(out, settings, resume)
    settings = yaml.safe_load((out / "benchmark.yml").read_text())
    jobs = [
        (a, s, int(timesteps), int(eval_tasks), liquid_model, str(configs / f"{a}.yml"))
        for a in algos
        for s in range(int(seeds))
    ]
    jobs = [(*j, str(out / j[0] / f"seed_{j[1]}")) for j in jobs]
    todo = [j for j in jobs if _final_row(Path(j[-1])) is None]
    bar = tqdm(
        total=len(jobs), initial=len(jobs) - len(todo), unit="run", desc="benchmark",
        disable=not progress,
    )  # fmt: skip
    if todo:
        ctx = mp.get_context("spawn")
        with ctx.Pool(min(int(workers), len(todo)), maxtasksperchild=1) as pool:
            for algo, seed in pool.imap_unordered(_train_one, todo):
                bar.update(1)
                bar.set_postfix_str(f"{algo} seed {seed} done")
    bar.close()
    rows = []
    for algo, seed, *_, run in jobs:
        final = _final_row(Path(run))
        rows.append({"algo": algo, "seed": seed, **{k: final[k] for k in RUN_COLUMNS[2:]}})
    with open(out / "runs.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=RUN_COLUMNS)
        w.writeheader()
        w.writerows(rows)
    references = _references(out, int(eval_tasks), liquid_model)
    plot_curves(out, algos, int(seeds), references)
    table = write_table(out, settings, rows, references)
    ref_tasks = _reference_tasks(out, int(eval_tasks), liquid_model)
    intervals = write_interval_table(out, settings, algos, int(seeds), ref_tasks)
    table.write_text(table.read_text() + "\n" + intervals)
    return table
