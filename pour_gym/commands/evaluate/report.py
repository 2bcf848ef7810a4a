"""The evaluation's report: per-condition statistics, ``summary.md``, figures, comparisons."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import yaml

from pour_gym.commands.evaluate.findings import findings_table
from pour_gym.commands.evaluate.runner import read_pours_csv, write_rows
from pour_gym.commands.evaluate.stats import SCHENCK_FOX_ML, physics_effects, summarize


def write_outputs(out: Path, rows, config: dict, command: str, wall_s: float) -> str:
    """Write ``pours.csv``, the report (:func:`write_report`), ``config.yml``, ``command.txt``."""
    out.mkdir(parents=True, exist_ok=True)
    write_rows(out / "pours.csv", rows)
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
    lines += [
        "",
        "Worst trial per cup, mean abs volume error (paper: Do & Burgard Sec. 4.7; "
        f"Schenck & Fox: {SCHENCK_FOX_ML:.0f} ml)",
        "",
        "| cup | worst trial | sim ml | paper ml |",
        "|---|---|---|---|",
    ]
    for w in worst:
        tr = w["trial"]
        lines.append(
            f"| {w['cup']} | {tr['experiment']}/{tr['liquid']}/{tr['condition']} | "
            f"{w['worst_ml']:.1f} | {w['paper_ml']:.1f} |"
        )
    text = "\n".join(lines)
    (out / "summary.md").write_text(text + "\n")
    label = f"{args.get('agent', '?')}, {args.get('liquid_model', 'particles')}"
    (out / "findings.md").write_text(
        "# The paper's findings on this run\n\n" + findings_table({label: rows}) + "\n"
    )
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


def _run_rows(folder: str | Path) -> list[dict]:
    path = Path(folder) / "pours.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: give the --out folder of a finished run")
    return read_pours_csv(path)


def _run_label(folder: str | Path) -> str:
    """A run's column title: its agent and liquid model (from config.yml), else its folder."""
    cfg = Path(folder) / "config.yml"
    args = (yaml.safe_load(cfg.read_text()) or {}).get("args", {}) if cfg.exists() else {}
    if "agent" in args:
        return f"{args['agent']}, {args.get('liquid_model', 'particles')} ({Path(folder).name})"
    return str(folder)


def findings(folders: list[str | Path]) -> str:
    """The paper's findings (:mod:`.findings`) on several finished runs, a column per run.

    Raises:
        FileNotFoundError: if a folder holds no ``pours.csv``.
    """
    runs = {}
    for d in folders:
        runs[_run_label(d)] = _run_rows(d)
    return findings_table(runs)


def _pour_key(row: dict) -> tuple:
    return (row["experiment"], row["condition"], row["liquid"], row["seed"], row["grid_seed"])


def compare(a: str | Path, b: str | Path) -> str:
    """Side-by-side per-condition table of two finished runs (e.g. particles vs flow).

    Raises:
        FileNotFoundError: if either folder holds no ``pours.csv``.
    """
    runs = []
    for d in (a, b):
        path = Path(d) / "pours.csv"
        if not path.exists():
            raise FileNotFoundError(f"{path} not found: give the --out folder of a finished run")
        runs.append(read_pours_csv(path))
    # The pours both runs hold (the same grid draw and seed), where they share any: a run over
    # three grid draws against one over the first is compared on that draw.
    keys = [{_pour_key(r) for r in rows} for rows in runs]
    common = keys[0] & keys[1]
    if common:
        runs = [[r for r in rows if _pour_key(r) in common] for rows in runs]
    tables = [
        {(t["experiment"], t["liquid"], t["condition"]): t for t in summarize(rows)[0]}
        for rows in runs
    ]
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
        lines.append(
            f"| {k[0]} | {k[1]} | {k[2]} | {x['n']}/{y['n']} | {x['mean_abs_mm']:.2f} | "
            f"{y['mean_abs_mm']:.2f} | {x['mean_signed_mm']:+.2f} | "
            f"{y['mean_signed_mm']:+.2f} |"
        )
    if both:
        ea = np.array([ta[k]["mean_abs_mm"] for k in both])
        eb = np.array([tb[k]["mean_abs_mm"] for k in both])
        sa = np.array([ta[k]["mean_signed_mm"] for k in both])
        sb = np.array([tb[k]["mean_signed_mm"] for k in both])
        corr = np.corrcoef(ea, eb)[0, 1] if len(both) > 2 else float("nan")
        lines += [
            "",
            f"{len(both)} conditions in both; mean abs error A {ea.mean():.2f} mm, "
            f"B {eb.mean():.2f} mm; mean signed A {sa.mean():+.2f}, B {sb.mean():+.2f} mm; "
            f"correlation of the per-condition mean abs errors {corr:.2f}.",
        ]
    for label, d in (("A", a), ("B", b)):
        effects = physics_effects(read_pours_csv(Path(d) / "pours.csv"))
        if effects:
            lines += ["", *effects_table(effects, f"{label}'s randomised physics")]
    return "\n".join(lines)


def effects_table(effects: list[dict], title: str) -> list[str]:
    """The lines of a Markdown table of :func:`~.stats.physics_effects`."""
    lines = [
        f"{title}: mean abs error (mm, +- its standard error) by thirds of each parameter's "
        "draws; effect: the outer thirds' difference, largest first",
        "",
        "| parameter | low third | mid third | high third | effect mm | worst |",
        "|---|---|---|---|---|---|",
    ]
    for e in effects:
        cells = [f"{lo:.3g}..{hi:.3g}: {m:.2f} +- {se:.2f}" for lo, hi, m, se in e["thirds"]]
        lines.append(
            f"| {e['name']} | {' | '.join(cells)} | {e['effect_mm']:.2f} +- "
            f"{e['effect_se_mm']:.2f} | {e['worst']} |"
        )
    return lines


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
            ax.bar(
                x,
                t["mean_abs_mm"],
                width * 0.9,
                yerr=t["std_mm"],
                capsize=3,
                color=f"C{j}",
                label=None if single or i else liq,
            )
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
        fig, axes = plt.subplots(nrow, cols, figsize=(13, 3.3 * nrow), sharey=True, squeeze=False)
        for ax, exp in zip(axes.ravel(), exps, strict=False):
            _bars(ax, [t for t in table if t["experiment"] == exp], exp)
            ax.set_title(exp)
        for ax in axes.ravel()[len(exps) :]:
            ax.set_visible(False)
        fig.suptitle("abs. height error per condition (bars: mean, whiskers: std, x: max)")
        fig.tight_layout()
        fig.savefig(out / "fig_all.png", dpi=110)
        plt.close(fig)
