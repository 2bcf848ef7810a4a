"""``pour-gym bench --against REV``: this tree's speed beside another commit's, in one run.

The chosen probes run in a git worktree of REV and in this tree, alternately, round after
round, each in a fresh process with a numba cache of its own (so neither tree loads the
other's compiled code, and the first round's compile is outside every timing). Every probe is
this tree's measurement code, run against either tree's package (``sys.path`` puts the tree
first), so both are measured alike; it uses only the APIs both sides have (``PourWorld``,
``Pour-v1``, the paper's controller). For each figure the run prints REV's and this tree's
median over the rounds, the ratio of the medians (this tree / REV, higher is faster), and the
ratios' spread (lowest and highest of the rounds' ratios), so a slowdown is seen the day it
is made.

Probes:

* ``physics``: the particle liquid (400 ml water, small bottle, blue cup), timed only while it
  pours: the bottle is tilted untimed until the stream has started, then held at 95 deg for
  the measured window, in which every control step pours (the probe reports whether it did);
  microseconds per particle-substep and control steps/s. ``POUR_GYM_THREADS`` passes through.
* ``env``: ``Pour-v1`` on the flow liquid with the paper's controller, env steps/s over a few
  seeded episodes.
* ``sensing``: ``Pour-v1`` on the particle liquid (400 ml water, small bottle, blue cup), the
  whole step (physics, the camera on the particles' surface and stream, the pipeline): tilted
  untimed at full wrist speed until liquid has landed in the cup, then held for the measured
  window; env steps/s.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

#: The probes: the code each fresh process runs (its last line printed is the figures' JSON).
PROBES = {
    "physics": """
import json, time
import numpy as np
from pour_gym.liquid import replay
from pour_gym.sim.world import PourWorld, WorldConfig
STEPS = {steps}
world = PourWorld("water", "small_opening", "blue", WorldConfig(liquid_model="particles"))
world.reset(400.0)
hold = np.radians(95.0)
# Untimed: the kernels loaded, the bottle tilted until the stream has started.
with replay.CACHE.off():
    while world.volumes().bottle_ml > 399.0 and world.time < 20.0:
        world.step(float(np.clip(4.0 * (hold - world.wrist_angle), -1.0, 1.0)))
    left = [world.volumes().bottle_ml]
    t0 = time.perf_counter()
    for _ in range(STEPS):
        world.step(float(np.clip(4.0 * (hold - world.wrist_angle), -1.0, 1.0)))
        left.append(world.volumes().bottle_ml)
    wall = time.perf_counter() - t0
n = world.liquid.n
subs = STEPS * world.config.substeps
print(json.dumps({{
    "us_per_particle_substep": wall / (subs * n) * 1e6,
    "control_steps_per_s": STEPS / wall,
    "poured_every_step": bool(np.all(np.diff(left) < 0)),
    "particles": n,
}}))
""",
    "env": """
import json, time
import gymnasium as gym
import numpy as np
import pour_gym
from agents.p_controller import PController
# The env id of the tree under test (older trees register Pour-v0).
env_id = "Pour-v1" if "Pour-v1" in gym.registry else "Pour-v0"
env = gym.make(env_id, liquid_model="flow")
agent = PController()
env.reset(seed=99)
env.step(np.array([0.5], np.float32))  # the kernels loaded outside the timing
steps, t0 = 0, time.perf_counter()
for seed in range({episodes}):
    obs, _ = env.reset(seed=seed)
    state, done = None, False
    while not done:
        action, state = agent.predict(obs, state=state)
        obs, _, term, trunc, _ = env.step(action)
        steps, done = steps + 1, term or trunc
wall = time.perf_counter() - t0
print(json.dumps({{"env_steps_per_s": steps / wall, "steps": steps}}))
""",
    "sensing": """
import json, time
import gymnasium as gym
import numpy as np
import pour_gym
env_id = "Pour-v1" if "Pour-v1" in gym.registry else "Pour-v0"
env = gym.make(env_id, liquid_model="particles", liquid="water", bottle="small_opening",
               cup="blue", initial_volume_ml=400, target_height_mm=60)
env.reset(seed=0)
# Untimed: the kernels loaded, the bottle tilted until liquid is in the cup.
info = {{"true_height_mm": 0.0}}
while info["true_height_mm"] <= 0.0:
    _, _, term, trunc, info = env.step(np.array([1.0], np.float32))
t0 = time.perf_counter()
for _ in range({steps}):
    env.step(np.array([0.0], np.float32))
wall = time.perf_counter() - t0
print(json.dumps({{"env_steps_per_s": {steps} / wall, "height_mm": info["true_height_mm"]}}))
""",
}
#: The figures compared, by probe, and whether higher is faster.
FIGURES = {
    "physics": {"us_per_particle_substep": False, "control_steps_per_s": True},
    "env": {"env_steps_per_s": True},
    "sensing": {"env_steps_per_s": True},
}


def resolve(rev: str, repo: Path) -> str:
    """The full commit id of ``rev`` in ``repo``.

    Raises:
        ValueError: if ``rev`` names no commit there (or ``repo`` is no git checkout).
    """
    proc = subprocess.run(
        ["git", "rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}"],
        cwd=repo,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0 or not proc.stdout.strip():
        raise ValueError(f"--against {rev!r}: no such commit in {repo} (a commit, tag or branch)")
    return proc.stdout.strip()


def _probe(tree: Path, probe: str, cache: Path, steps: int, episodes: int) -> dict:
    """One probe in a fresh process on ``tree``'s package, its numba cache in ``cache``."""
    code = PROBES[probe].format(steps=steps, episodes=episodes)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(tree)}
    proc = subprocess.run(
        [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(tree)!r})\n{code}"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise ValueError(f"the {probe} probe failed in {tree}: {tail}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compare(
    rev: str,
    probes: list[str],
    rounds: int = 3,
    steps: int = 40,
    episodes: int = 3,
    repo: str | Path | None = None,
    progress=None,
) -> dict:
    """Run ``probes`` in a worktree of ``rev`` and in ``repo`` (default: this package's
    checkout), alternating, ``rounds`` times (after one untimed round that compiles).

    Args:
        rev: The commit to compare with.
        probes: Names in :data:`PROBES`.
        rounds: Timed rounds per tree (>= 1).
        steps: Control steps of the physics probe's measured window.
        episodes: Episodes of the env probe.
        repo: The tree measured against ``rev``.
        progress: Called with a line per finished probe (e.g. ``print``).

    Returns:
        ``{"rev": commit, "head": commit or "tree", "rounds": [...], "figures": {name: {...}}}``:
        per figure REV's and the tree's medians, the ratio of the medians (higher: this tree
        faster) and the lowest and highest of the rounds' ratios.

    Raises:
        ValueError: on an unknown probe, a bad count or a ``rev`` that names no commit.
    """
    bad = [p for p in probes if p not in PROBES]
    if bad or not probes:
        raise ValueError(
            f"unknown bench part {bad[0] if bad else ''!r}; valid: {', '.join(PROBES)}"
        )
    if rounds < 1 or steps < 1 or episodes < 1:
        raise ValueError("--rounds, steps and episodes must be >= 1")
    repo = Path(repo) if repo else Path(__file__).resolve().parents[2]
    commit = resolve(rev, repo)
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True
    ).stdout.strip()
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        cwd=repo,
        capture_output=True,
        text=True,
    ).stdout.strip()
    log = progress or (lambda line: None)
    with tempfile.TemporaryDirectory(prefix="pour_gym_bench_") as tmp:
        worktree = Path(tmp) / "rev"
        subprocess.run(
            ["git", "worktree", "add", "--detach", "--force", str(worktree), commit],
            cwd=repo,
            capture_output=True,
            check=True,
        )
        trees = {"rev": worktree, "tree": repo}
        caches = {k: Path(tmp) / f"numba_{k}" for k in trees}
        try:
            for side, tree in trees.items():  # compile each side's kernels, untimed
                for probe in probes:
                    _probe(tree, probe, caches[side], 2, 1)
            results = []
            for r in range(rounds):
                # Alternate which side goes first, so a drift of the machine weighs on both.
                order = ["rev", "tree"] if r % 2 == 0 else ["tree", "rev"]
                row = {}
                for side in order:
                    for probe in probes:
                        row[f"{side}:{probe}"] = _probe(
                            trees[side], probe, caches[side], steps, episodes
                        )
                        log(f"round {r + 1}/{rounds} {side} {probe}: {row[f'{side}:{probe}']}")
                results.append(row)
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(worktree)],
                cwd=repo,
                capture_output=True,
            )
    figures = {}
    for probe in probes:
        for name, faster_up in FIGURES[probe].items():
            a = np.array([row[f"rev:{probe}"][name] for row in results])
            b = np.array([row[f"tree:{probe}"][name] for row in results])
            ratios = b / a if faster_up else a / b
            median = (np.median(b) / np.median(a)) if faster_up else np.median(a) / np.median(b)
            figures[f"{probe}: {name}"] = {
                "rev": float(np.median(a)),
                "tree": float(np.median(b)),
                "ratio": float(median),
                "ratio_low": float(ratios.min()),
                "ratio_high": float(ratios.max()),
            }
    poured = {
        side: all(row[f"{side}:physics"]["poured_every_step"] for row in results)
        for side in trees
        if "physics" in probes
    }
    return {
        "rev": commit,
        "head": head + (" +changes" if dirty else ""),
        "rounds": results,
        "figures": figures,
        "poured_every_step": poured,
    }


def table(res: dict, rev: str) -> str:
    """The comparison as text: a line per figure."""
    lines = [
        f"bench --against {rev} ({res['rev'][:12]}) at {res['head'][:12]}"
        f"{' +changes' if res['head'].endswith('+changes') else ''}, "
        f"{len(res['rounds'])} rounds, the sides alternating",
        f"  {'figure':44s} {'rev':>10s} {'tree':>10s} {'speed ratio':>12s} {'rounds':>16s}",
    ]
    for name, f in res["figures"].items():
        lines.append(
            f"  {name:44s} {f['rev']:10.3f} {f['tree']:10.3f} {f['ratio']:11.2f}x"
            f"   {f['ratio_low']:.2f}-{f['ratio_high']:.2f}x"
        )
    for side, ok in res["poured_every_step"].items():
        lines.append(f"  physics window poured in every step ({side}): {'yes' if ok else 'NO'}")
    lines.append("  speed ratio: this tree's speed over REV's (> 1: this tree is faster)")
    return "\n".join(lines)
