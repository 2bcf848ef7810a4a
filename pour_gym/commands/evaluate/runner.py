"""Running pours: one pour to its end with an agent, a grid of them in a process pool.

Every finished pour is appended to ``pours.partial.csv`` at once, with what made the run
(agent, liquid model, grid) recorded beside it, so an interrupted run resumes and a resume with
other arguments is refused.
"""

from __future__ import annotations

import csv
import hashlib
import json
import multiprocessing as mp
import queue
from dataclasses import asdict
from pathlib import Path

import numpy as np

from pour_gym.commands.evaluate.grid import PourSpec
from pour_gym.task import TASK_KEYS
from pour_gym.world.catalog import cup_with_depth

CSV_COLUMNS = (
    "experiment",
    "condition",
    *TASK_KEYS,
    "seed",
    "grid_seed",
    "final_true_height_mm",
    "error_mm",
    "abs_error_mm",
    "error_ml",
    "abs_error_ml",
    "spill_ml",
    "duration_s",
    "success",
    "steps",
    "terminated",
)
#: The key of ``run_pour``'s ``env_kwargs`` that names cups made deeper or shallower.
CUP_DEPTHS = "_cup_depths"
#: Prefix of a randomised run's columns of the drawn physics (``physics_discharge_scale``, ...).
PHYSICS_PREFIX = "physics_"


def columns(ranges: dict | None = None) -> tuple[str, ...]:
    """The columns of ``pours.csv``: :data:`CSV_COLUMNS`, then the drawn physics of a
    randomised run (one per parameter of ``ranges``)."""
    return CSV_COLUMNS + tuple(PHYSICS_PREFIX + k for k in (ranges or {}))


def run_pour(
    spec: PourSpec,
    agent: str = "p-controller",
    liquid_model: str = "particles",
    env_kwargs: dict | None = None,
    state_rung: bool = False,
) -> dict:
    """Run one pour to its end and score it against the settled ground truth.

    Args:
        spec: The pour.
        agent: An agent spec (:func:`agents.loader.load_agent`).
        liquid_model: ``"particles"`` or ``"flow"`` (see
            :class:`~pour_gym.sim.world.WorldConfig`).
        env_kwargs: Further ``Pour-v1`` arguments (e.g. the latencies, ``randomize``: the
            physics is then drawn from the pour's seed, the same for every agent, and the row
            holds the draws as ``physics_*`` columns).
        state_rung: Allow ``obs_mode="state"`` in ``env_kwargs`` (the agent then sees the
            simulator's true state: a result of another rung, said so wherever it is shown).

    ``env_kwargs[CUP_DEPTHS]``, a {cup name: depth mm} map, pours into those catalog cups made
    that deep (:func:`pour_gym.world.catalog.cup_with_depth`; a sensitivity run).

    The pour always starts upright (``reset`` with its seed alone: no curriculum's start).

    Raises:
        ValueError: on the state rung not asked for by name.
    """
    import gymnasium as gym

    import pour_gym  # noqa: F401  (registers Pour-v1)
    from agents.loader import load_agent

    policy = load_agent(agent)
    # A policy trained with observation options acts in an env made with them.
    env_kwargs = {**getattr(policy, "env_kwargs", {}), **(env_kwargs or {})}
    depths = env_kwargs.pop(CUP_DEPTHS, None) or {}
    cup = cup_with_depth(spec.cup, depths[spec.cup]) if spec.cup in depths else spec.cup
    if env_kwargs.get("obs_mode", "camera") != "camera" and not state_rung:
        raise ValueError(
            "obs_mode 'state' (the simulator's true state) is no evaluation of a pour seen by "
            "the camera: ask for the state rung by name (state_rung=True)"
        )
    env = gym.make(
        "Pour-v1",
        liquid=spec.liquid,
        bottle=spec.bottle,
        cup=cup,
        initial_volume_ml=spec.initial_volume_ml,
        target_height_mm=spec.target_height_mm,
        initial_cup_height_mm=spec.initial_cup_height_mm,
        liquid_model=liquid_model,
        **(env_kwargs or {}),
    )
    obs, info = env.reset(seed=spec.seed)
    state, start = None, np.array([True])
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.array([False])
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
    dt = env.unwrapped.world.control_dt
    cup = env.unwrapped.world.cup  # the pour's own (a randomised cup's shape is drawn)
    env.close()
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
        "duration_s": round(steps * dt, 2),
        "success": bool(info["is_success"]),
        "steps": steps,
        "terminated": bool(terminated),
        **{PHYSICS_PREFIX + k: round(v, 6) for k, v in info["physics"].items()},
    }


def _worker(args):
    return run_pour(*args)


def _spec_key(row) -> tuple:
    return tuple(str(row[k]) for k in ("experiment", "condition", "liquid", "seed", "grid_seed"))


def run_info(
    agent: str,
    liquid_model: str,
    grid: dict,
    agent_sha1: str | None = None,
    randomize: dict | None = None,
) -> dict:
    """What makes a run's rows: the agent (its spec and, given, the hash of the files it is
    loaded from: :func:`agents.loader.agent_sha1`), the liquid model, the grid (by its hash)
    and, for a randomised run, the ranges its physics is drawn from."""
    text = json.dumps(grid, sort_keys=True, default=str)
    info = {
        "agent": agent,
        "liquid_model": liquid_model,
        "grid_sha1": hashlib.sha1(text.encode()).hexdigest(),
    }
    if agent_sha1 is not None:
        info["agent_sha1"] = agent_sha1
    if randomize:
        info["randomize"] = {k: list(v) for k, v in randomize.items()}
    return info


def _info_path(partial: Path) -> Path:
    return partial.with_name(partial.name + ".json")


def read_pours_csv(path: Path) -> list[dict]:
    """Rows of a ``pours.csv`` (or of an interrupted run's ``pours.partial.csv``), parsed.

    A row cut short (the run was killed while writing it) is left out.
    """
    if not path.exists():
        return []
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            if None in r.values() or None in r:
                continue
            try:
                for k, v in r.items():
                    if k in ("experiment", "condition", "liquid", "bottle", "cup"):
                        continue
                    r[k] = v == "True" if v in ("True", "False") else float(v)
                r["seed"], r["steps"] = int(r["seed"]), int(r["steps"])
                r["grid_seed"] = int(r.get("grid_seed", 0))
            except ValueError:
                continue
            rows.append(r)
    return rows


def row_columns(rows: list[dict]) -> tuple[str, ...]:
    """The columns of ``rows``: :data:`CSV_COLUMNS` and their ``physics_*`` columns, if any."""
    extra = [k for k in (rows[0] if rows else {}) if k.startswith(PHYSICS_PREFIX)]
    return CSV_COLUMNS + tuple(extra)


def write_rows(path: Path, rows: list[dict], cols: tuple[str, ...] | None = None) -> None:
    cols = row_columns(rows) if cols is None else cols
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in cols})


BACKENDS = ("local", "ray")


def check_backend(backend: str, address: str | None) -> None:
    """Fail early, in one line, on a backend that cannot run here.

    Raises:
        ValueError: on an unknown backend, ray not installed, or an unreachable ``address``.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if backend == "local":
        if address:
            raise ValueError("--address is for --backend ray")
        return
    import importlib.util

    if importlib.util.find_spec("ray") is None:
        raise ValueError('--backend ray needs ray: pip install "pour_gym[ray]"')
    if address and address != "auto":
        import socket

        host, _, port = address.rpartition(":")
        try:
            with socket.create_connection((host or "127.0.0.1", int(port)), timeout=3):
                pass
        except (OSError, ValueError) as err:
            raise ValueError(f"--address {address}: no Ray cluster answers there ({err})") from None


def _ray_results(jobs: list, workers: int, address: str | None):
    """Rows of the jobs as they finish, each pour a Ray task (one CPU each)."""
    import ray

    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    task = ray.remote(num_cpus=1)(_worker)
    pending = [task.remote(j) for j in jobs]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        for ref in pending:
            ray.cancel(ref)
        if not address:
            ray.shutdown()


def fill_key(spec: PourSpec) -> tuple:
    """What a pour's particle steps before the liquid's arrival depend on: its fill (liquid,
    bottle, volume, pre-fill) and its cup, unless the cup is empty (then no particle comes
    near the cup until the onset, and the steps are the same in every catalog cup)."""
    cup = spec.cup if spec.initial_cup_height_mm > 0 else None
    return (spec.liquid, spec.bottle, cup, spec.initial_volume_ml, spec.initial_cup_height_mm)


def fill_groups(jobs: list) -> list[list]:
    """The jobs grouped by :func:`fill_key`, largest group first, each in the given order.

    The pours of a group start from the same settled particle state, and a controller that
    searches at a fixed speed commands them alike until the liquid arrives, so run in one
    process they replay the first pour's steps (:mod:`pour_gym.liquid.replay`) instead of
    solving them again.
    """
    groups: dict[tuple, list] = {}
    for job in jobs:
        groups.setdefault(fill_key(job[0]), []).append(job)
    # Largest first, so that the pool's last groups are small and the cores end together.
    return sorted(groups.values(), key=len, reverse=True)


_ROWS = None  # a pool worker's queue of finished rows


def _init_group_worker(rows) -> None:
    global _ROWS
    _ROWS = rows


def _group_worker(group: list) -> int:
    for job in group:
        _ROWS.put(_worker(job))
    return len(group)


def _pool_results(jobs: list, workers: int):
    """Rows of the jobs as they finish, each fill group in one process of a local pool."""
    ctx = mp.get_context("spawn")
    rows = ctx.Queue()
    with ctx.Pool(workers, initializer=_init_group_worker, initargs=(rows,)) as pool:
        # One group per task, unordered: pours differ several-fold in length.
        result = pool.map_async(_group_worker, fill_groups(jobs), chunksize=1)
        for _ in range(len(jobs)):
            while True:
                try:
                    yield rows.get(timeout=1.0)
                    break
                except queue.Empty:
                    if not result.ready():
                        continue
                    result.get()  # a worker's exception, raised here
                    try:  # all done: the last rows may still be in the queue's pipe
                        yield rows.get(timeout=10.0)
                        break
                    except queue.Empty:
                        raise RuntimeError("the pool's workers ended without all rows") from None


def _results(jobs: list, workers: int, backend: str = "local", address: str | None = None):
    """Rows of the jobs as they finish (local process pool, or Ray)."""
    if backend == "ray":
        yield from _ray_results(jobs, workers, address)
        return
    if workers <= 1:
        for group in fill_groups(jobs):
            for j in group:
                yield _worker(j)
    elif jobs:
        yield from _pool_results(jobs, workers)


def run_grid(
    specs: list[PourSpec],
    agent: str,
    workers: int,
    partial: Path | None = None,
    liquid_model: str = "particles",
    info: dict | None = None,
    backend: str = "local",
    address: str | None = None,
) -> list[dict]:
    """Run the pours; each finished row is appended to ``partial`` at once, so nothing is lost.

    Rows already in ``partial`` (from an interrupted run with the same ``info``: agent, liquid
    model, grid) are not rerun, whichever backend ran them (``local`` process pool or ``ray``,
    at ``address`` or on a local Ray with ``workers`` CPUs). Returns the rows in the order of
    ``specs``.

    Raises:
        ValueError: if ``partial`` was written by a run with another ``info``.
    """
    from tqdm import tqdm

    info = info if info is not None else {"agent": agent, "liquid_model": liquid_model}
    ranges = info.get("randomize")
    cols = columns(ranges)
    env_kwargs = {"randomize": {k: tuple(v) for k, v in ranges.items()}} if ranges else None
    if info.get("cup_depths"):
        env_kwargs = {**(env_kwargs or {}), CUP_DEPTHS: dict(info["cup_depths"])}
    done = {}
    if partial is not None:
        partial.parent.mkdir(parents=True, exist_ok=True)
        meta = _info_path(partial)
        if partial.exists():
            old = json.loads(meta.read_text()) if meta.exists() else None
            if old != info:
                diff = [k for k in info if (old or {}).get(k) != info[k]]
                raise ValueError(
                    f"{partial} was written by another run (its {', '.join(diff) or 'record'} "
                    f"differs: {old}); resume with the same --agent (the same policy or gains "
                    "files), --liquid-model and grid, or choose another --out"
                )
            done = {_spec_key(r): r for r in read_pours_csv(partial)}
        # Rewrite what survived, so a row cut short by a kill is not continued.
        write_rows(partial, list(done.values()), cols)
        meta.write_text(json.dumps(info, indent=1) + "\n")
    rung = bool(info.get("state_rung"))
    jobs = [
        (s, agent, liquid_model, env_kwargs, rung)
        for s in specs
        if _spec_key(asdict(s)) not in done
    ]
    fh = open(partial, "a", newline="") if partial is not None else None  # closed below
    writer = csv.DictWriter(fh, fieldnames=cols) if fh is not None else None
    bar = tqdm(total=len(specs), initial=len(specs) - len(jobs), desc="pours", unit="pour")
    try:
        for row in _results(jobs, workers, backend, address):
            done[_spec_key(row)] = row
            if writer is not None:
                writer.writerow({k: row[k] for k in cols})
                fh.flush()
            bar.update()
    finally:
        bar.close()
        if fh is not None:
            fh.close()
    return [done[_spec_key(asdict(s))] for s in specs]
