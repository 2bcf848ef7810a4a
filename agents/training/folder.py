"""The run folder: ``progress.csv``, checkpoints, the best checkpoint, the learning curve,
and what the loader needs beside a residual policy."""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

import yaml

#: Beside a residual policy's zip: the kwargs of its :class:`agents.residual.ResidualAction`.
RESIDUAL_FILE = "residual.json"
PROGRESS_COLUMNS = (
    "timesteps",
    "wall_s",
    "eval_mean_abs_error_mm",
    "eval_spill_ml",
    "eval_success_rate",
    "eval_pour_time_s",
)


def write_progress(out: Path, row: dict) -> None:
    """Append one evaluation row to ``progress.csv`` (header first; a file begun with fewer
    columns keeps its own)."""
    path = out / "progress.csv"
    fresh = not path.exists()
    columns = PROGRESS_COLUMNS
    if not fresh:
        with open(path, newline="") as fh:
            columns = next(csv.reader(fh), None) or PROGRESS_COLUMNS
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        if fresh:
            w.writeheader()
        w.writerow(row)


def best_checkpoint(out: Path) -> int | None:
    """Timesteps of the run's best evaluated checkpoint: the lowest held-out mean abs error
    among the checkpoints whose held-out success rate is within one pour of the highest
    (None before the first evaluation), those of a critic warm-up (``--critic-warmup``: the
    policy still the start's) left out.

    One pour of slack: with many held-out tasks a single failed pour moves the success rate
    less than the error separates the checkpoints, and ranking by success first then picks a
    less accurate policy for one pour (the run's ``config.yml`` gives the number of tasks;
    without it no slack).
    """
    path = Path(out) / "progress.csv"
    if not path.exists():
        return None
    slack, warmup = 0.0, 0
    used = Path(out) / "config.yml"
    if used.is_file():
        saved = yaml.safe_load(used.read_text()) or {}
        n_tasks = len(saved.get("eval_tasks") or [])
        slack = 1.0 / n_tasks if n_tasks else 0.0
        warmup = int((saved.get("args") or {}).get("critic_warmup") or 0)
    with open(path, newline="") as fh:
        # A checkpoint of the critic's warm-up acts as the run's start did: never the choice.
        rows = [r for r in csv.DictReader(fh) if int(r["timesteps"]) > warmup]
    if not rows:
        return None
    top = max(float(r["eval_success_rate"]) for r in rows)
    near = [r for r in rows if float(r["eval_success_rate"]) >= top - slack - 1e-9]
    best = min(
        near,
        key=lambda r: (float(r["eval_mean_abs_error_mm"]), -float(r["eval_success_rate"])),
    )
    return int(best["timesteps"])


def save_checkpoint(model, out: Path, timesteps: int, wall_s: float) -> None:
    """The model, its statistics and, for an off-policy algorithm, its replay buffer (the
    latest only: it is the run's size, not the model's) as checkpoint ``timesteps``."""
    ck = out / "checkpoints"
    ck.mkdir(exist_ok=True)
    model.save(ck / f"model_{timesteps}.zip")
    if hasattr(model, "save_replay_buffer"):
        model.save_replay_buffer(ck / f"model_{timesteps}.replay_buffer.pkl")
        for old in ck.glob("model_*.replay_buffer.pkl"):
            if old.name != f"model_{timesteps}.replay_buffer.pkl":
                old.unlink()
    vecnorm = model.get_vec_normalize_env()
    if vecnorm is not None:
        vecnorm.save(str(ck / f"model_{timesteps}.vecnormalize.pkl"))
    (ck / "latest.json").write_text(json.dumps({"timesteps": timesteps, "wall_s": wall_s}))


def plot_learning_curve(out: Path) -> None:
    """``learning_curve.png`` from ``progress.csv``: eval error and success over timesteps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(out / "progress.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    t = [int(r["timesteps"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(t, [float(r["eval_mean_abs_error_mm"]) for r in rows], "o-", color="C0")
    ax.set_xlabel("timesteps")
    ax.set_ylabel("held-out mean abs error [mm]", color="C0")
    ax2 = ax.twinx()
    ax2.plot(t, [100 * float(r["eval_success_rate"]) for r in rows], "s--", color="C1")
    ax2.set_ylabel("success [%]", color="C1")
    ax2.set_ylim(-5, 105)
    used = out / "config.yml"
    algo = (yaml.safe_load(used.read_text()) or {}).get("algo", "ppo") if used.is_file() else "ppo"
    ax.set_title(f"{algo.upper()} on Pour-v1: deterministic policy on the held-out tasks")
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=110)
    plt.close(fig)


def latest_checkpoint(out: Path) -> tuple[Path, float]:
    """The run's latest checkpoint (its path without suffix) and the wall time it was at, s.

    Raises:
        FileNotFoundError: if ``out`` holds no checkpoint.
    """
    latest = out / "checkpoints" / "latest.json"
    if not latest.exists():
        raise FileNotFoundError(f"--resume: no checkpoint in {out / 'checkpoints'}")
    state = json.loads(latest.read_text())
    return out / "checkpoints" / f"model_{state['timesteps']}", float(state["wall_s"])


def write_residual(out: Path, residual: dict) -> None:
    """What the loader needs to replay a residual policy on its base
    (:func:`agents.loader.load_sb3`), beside the run's models and its checkpoints."""
    (out / "checkpoints").mkdir(exist_ok=True)
    for folder in (out, out / "checkpoints"):
        (folder / RESIDUAL_FILE).write_text(json.dumps(residual, sort_keys=True) + "\n")


def append_command(out: Path) -> None:
    """Add this invocation's command line to ``command.txt`` (one line per start or resume)."""
    command = " ".join(["pour-gym", *sys.argv[1:]]) if sys.argv[1:] else "pour-gym train"
    with open(out / "command.txt", "a") as fh:
        fh.write(command + "\n")


def save_final(model, out: Path) -> None:
    """The final model (and its statistics), and the best checkpoint as ``best_model.zip``
    with ``best_model.txt`` saying which it is (:func:`best_checkpoint`)."""
    model.save(out / "model.zip")
    if model.get_vec_normalize_env() is not None:
        model.get_vec_normalize_env().save(str(out / "vecnormalize.pkl"))
    best = best_checkpoint(out)
    if best is not None:
        ck = out / "checkpoints" / f"model_{best}"
        shutil.copyfile(str(ck) + ".zip", out / "best_model.zip")
        if Path(str(ck) + ".vecnormalize.pkl").exists():
            shutil.copyfile(str(ck) + ".vecnormalize.pkl", out / "best_model.vecnormalize.pkl")
        (out / "best_model.txt").write_text(
            f"checkpoint {best}: lowest held-out mean abs error within one pour of the highest "
            "held-out success\n"
        )
