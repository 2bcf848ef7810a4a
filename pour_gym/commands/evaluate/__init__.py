"""``pour-gym evaluate``: rerun the paper's experiments (Sec. 4) with an agent.

Expands the grid (:mod:`.grid`) into pours, runs them (:mod:`.runner`) in a process pool with a
progress bar, and writes ``pours.csv``, ``summary.md``, one figure per experiment, ``config.yml``
and ``command.txt`` into the output folder (:mod:`.report`).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pour_gym
from pour_gym.commands.evaluate.grid import PourSpec, expand, load_grid, validate_grid
from pour_gym.commands.evaluate.report import (
    compare,
    findings,
    report,
    summarize,
    write_outputs,
)
from pour_gym.commands.evaluate.runner import (
    CSV_COLUMNS,
    check_backend,
    read_pours_csv,
    run_grid,
    run_info,
    run_pour,
)

__all__ = [
    "CSV_COLUMNS",
    "PourSpec",
    "compare",
    "expand",
    "findings",
    "load_grid",
    "main",
    "read_pours_csv",
    "report",
    "run_grid",
    "run_pour",
    "summarize",
    "validate_grid",
    "write_outputs",
]


def main(
    agent: str,
    experiment: str,
    pours: int | None,
    workers: int,
    out: str,
    grid_path: str | None = None,
    resume: bool = False,
    liquid_model: str = "particles",
    backend: str = "local",
    address: str | None = None,
    randomize: str | None = None,
    state_rung: bool = False,
    grid_seeds: int = 1,
    cup_depths: dict[str, float] | None = None,
) -> list[dict]:
    """Run an evaluation and write its outputs into ``out`` (see the module docstring).

    Args:
        agent: An agent spec (:func:`agents.loader.load_agent`).
        experiment: experiment name(s), comma-separated, or ``all``.
        pours: pours per condition (None: the grid's).
        workers: processes.
        out: output folder.
        grid_path: experiment grid YAML (None: the packaged paper grid).
        resume: finish an interrupted run in ``out`` (its ``pours.partial.csv``).
        liquid_model: ``"particles"`` or ``"flow"``.
        backend: ``local`` (process pool) or ``ray`` (each pour a Ray task).
        address: A Ray cluster to join (``ray`` only; default: a local Ray).
        randomize: Randomised physics per pour (:func:`pour_gym.randomize.load_ranges`: a set's
            name, ``default`` or ``heldout``, or a YAML file of ranges), drawn from each pour's
            seed; None: the nominal physics.
        state_rung: Allow a policy trained on the simulator's true state (``obs_mode="state"``,
            read from its run) to act on it: a result of the state rung, recorded as such.
        grid_seeds: Independent draws of the grid to run (its seed, then the next ones).
        cup_depths: {cup name: depth mm}: pour into those cups made that deep inside (a
            sensitivity run; the pours a cup so made cannot hold are left out, and counted).
    """
    from agents.loader import agent_sha1, load_agent
    from pour_gym.randomize import load_ranges
    from pour_gym.sim.world import LIQUID_MODELS

    if liquid_model not in LIQUID_MODELS:
        raise ValueError(
            f"unknown liquid model {liquid_model!r}; valid: {', '.join(LIQUID_MODELS)}"
        )
    check_backend(backend, address)
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    ranges = None if randomize is None else load_ranges(randomize, liquid_model)
    grid = load_grid(grid_path)
    exps = None if experiment == "all" else [e.strip() for e in experiment.split(",")]
    specs = expand(grid, exps, pours, grid_seeds)
    if cup_depths:
        specs = _fit_depths(specs, cup_depths)
    policy = load_agent(agent)  # fail early on a bad agent
    rung = getattr(policy, "env_kwargs", {}).get("obs_mode", "camera")
    if rung != "camera" and not state_rung:
        raise ValueError(
            f"{agent} acts on the simulator's true state (obs_mode {rung!r}): pass --state-rung "
            "to evaluate it on that rung"
        )
    partial = Path(out) / "pours.partial.csv"
    if partial.exists() and not resume:
        raise FileExistsError(
            f"{partial} holds rows of an unfinished run: pass --resume to finish it, "
            "or choose another --out"
        )
    t0 = time.perf_counter()
    info = run_info(agent, liquid_model, grid, agent_sha1(agent), ranges)
    if state_rung:
        info["state_rung"] = True
    if cup_depths:
        info["cup_depths"] = {k: float(v) for k, v in sorted(cup_depths.items())}
    rows = run_grid(specs, agent, workers, partial, liquid_model, info, backend, address)
    wall = time.perf_counter() - t0
    command = " ".join(["pour-gym", *sys.argv[1:]]) if sys.argv[1:] else "pour-gym evaluate"
    config = {
        "env_id": pour_gym.ENV_ID,
        "pour_gym_version": pour_gym.__version__,
        "grid": grid,
        "args": {
            "agent": agent,
            "experiment": experiment,
            "pours": pours,
            "workers": workers,
            "out": out,
            "liquid_model": liquid_model,
            "resume": resume,
            "backend": backend,
            "randomize": randomize,
            "state_rung": bool(state_rung),
            "grid_seeds": int(grid_seeds),
            "cup_depths": dict(cup_depths or {}),
        },
        "observation_rung": rung,
        "agent_sha1": info["agent_sha1"],
    }
    if ranges:
        config["randomize"] = info["randomize"]
    text = write_outputs(Path(out), rows, config, command, wall)
    partial.unlink()
    partial.with_name(partial.name + ".json").unlink(missing_ok=True)
    print(text)
    return rows


def _fit_depths(specs: list, cup_depths: dict[str, float]) -> list:
    """The pours that cups made ``cup_depths`` deep can hold (:func:`pour_gym.task.feasible`);
    says how many were left out.

    Raises:
        ValueError: on a cup that is not in the catalog.
    """
    from pour_gym.task import feasible
    from pour_gym.world.catalog import CUPS, cup_with_depth

    unknown = [c for c in cup_depths if c not in CUPS]
    if unknown:
        raise ValueError(f"--cup-depth: unknown cup {unknown[0]!r}; valid: {', '.join(CUPS)}")
    cups = {c: cup_with_depth(c, d) for c, d in cup_depths.items()}
    kept = [
        s
        for s in specs
        if s.cup not in cups
        or feasible(cups[s.cup], s.initial_volume_ml, s.target_height_mm, s.initial_cup_height_mm)
    ]
    if len(kept) < len(specs):
        print(f"--cup-depth: {len(specs) - len(kept)} pours left out (the cup cannot hold them)")
    return kept
