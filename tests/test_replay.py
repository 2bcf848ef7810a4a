"""The particle liquid's replay of steps already solved: exact, and only where the history is."""

from dataclasses import replace

import numpy as np
import pytest

from pour_gym.commands.evaluate import expand, load_grid
from pour_gym.commands.evaluate.runner import fill_groups
from pour_gym.liquid import replay
from pour_gym.sim.world import PourWorld

# Shared 18 steps of tilting (past the onset of 300 ml: liquid in flight and in the cup), then
# two different continuations.
SHARED = [1.0] * 18
A = SHARED + [0.0] * 8
B = SHARED + [-1.0] * 8


def _run(world, commands, volume=300.0, pre_mm=0.0):
    world.reset(volume, pre_mm)
    for c in commands:
        world.step(c)
    liq = world.liquid
    return liq.positions(), liq._v.copy(), liq.regions(), liq._active.copy(), liq.volumes()


@pytest.fixture(scope="module")
def world():
    w = PourWorld("water", "small_opening", "blue")
    yield w
    w.close()


@pytest.mark.heavy
def test_a_replayed_prefix_then_solved_steps_equal_a_pour_solved_throughout(world):
    with replay.CACHE.off():
        fresh = _run(world, B)
    assert fresh[4].cup_ml > 0 and fresh[4].flight_ml + fresh[4].cup_ml > 5.0  # it poured
    replay.CACHE.clear()
    _run(world, A)
    assert (replay.CACHE.hits, replay.CACHE.misses) == (0, len(A))
    got = _run(world, B)
    # B replayed A's shared steps (and those its wrist's braking ramp shares with A's: the
    # same poses) and solved its own, from the replayed state.
    shared = replay.CACHE.hits
    assert len(SHARED) <= shared < len(B) and replay.CACHE.misses == len(A) + len(B) - shared
    for a, b in zip(fresh[:4], got[:4], strict=True):
        assert np.array_equal(a, b)
    assert fresh[4] == got[4]
    # A whole repeat replays every step and ends in the same state.
    again = _run(world, B)
    assert replay.CACHE.hits == shared + len(B)
    assert all(np.array_equal(a, b) for a, b in zip(got[:4], again[:4], strict=True))


@pytest.mark.heavy
def test_pours_into_other_empty_cups_share_the_steps_before_the_liquid_comes_near():
    """The pours of a fill into the blue and then the text cup share the steps in which no
    particle came near a cup, and only those; the text cup's pour then equals it solved
    throughout, and a pre-filled cup (liquid in it from the start) shares none."""
    blue = PourWorld("water", "small_opening", "blue")
    text = PourWorld("water", "small_opening", "text")
    with replay.CACHE.off():
        fresh = _run(text, A)
        # The first step in which a particle is within reach of a cup (ends inside the probe).
        text.reset(300.0)
        near = None
        for k, c in enumerate(A):
            text.step(c)
            x = text.liquid.positions()
            r, lo, hi = text.liquid._probe[:3]
            inside = (np.hypot(x[:, 0], x[:, 1]) <= r) & (x[:, 2] >= lo) & (x[:, 2] <= hi)
            if near is None and inside.any():
                near = k
    assert fresh[4].cup_ml > 5.0 and near is not None and 5 < near < len(A)
    replay.CACHE.clear()
    _run(blue, A)
    got = _run(text, A)
    # Shared: the steps before the first in which the liquid came near (at most that one:
    # a query inside the probe may come before the step's end).
    assert near - 1 <= replay.CACHE.hits <= near
    for a, b in zip(fresh[:4], got[:4], strict=True):
        assert np.array_equal(a, b)
    assert fresh[4] == got[4]
    replay.CACHE.clear()
    _run(blue, SHARED[:5], pre_mm=15.0)
    _run(text, SHARED[:5], pre_mm=15.0)
    assert replay.CACHE.hits == 0
    blue.close()
    text.close()


@pytest.mark.heavy
def test_pours_that_part_before_the_liquid_comes_near_share_only_their_common_steps(world):
    """Keyed without the cup (no particle near it yet), a step is still keyed by its poses."""
    C = SHARED[:8] + [0.0] * 4
    D = SHARED[:8] + [1.0] * 4
    with replay.CACHE.off():
        fresh = _run(world, D)
    replay.CACHE.clear()
    _run(world, C)
    got = _run(world, D)
    assert 8 <= replay.CACHE.hits < len(D)
    for a, b in zip(fresh[:4], got[:4], strict=True):
        assert np.array_equal(a, b)


@pytest.mark.heavy
def test_another_fill_or_liquid_is_not_replayed(world):
    replay.CACHE.clear()
    _run(world, SHARED[:5])
    _run(world, SHARED[:5], volume=310.0)
    other = PourWorld("milk", "small_opening", "blue")
    _run(other, SHARED[:5])
    other.close()
    assert replay.CACHE.hits == 0 and replay.CACHE.misses == 15


def test_the_cache_keeps_to_its_bound():
    cache = replay.ReplayCache(max_mb=1.0)
    state = (np.zeros(40_000),)  # 0.31 MiB
    for k in range(5):
        cache.put(replay.digest(k), state)
    assert len(cache) == 3 and cache.nbytes <= 2**20
    assert cache.get(replay.digest(0)) is None and cache.get(replay.digest(4)) is not None
    off = replay.ReplayCache(max_mb=0)
    off.put(replay.digest(0), state)
    assert len(off) == 0 and not off.enabled


def test_bad_bound_in_the_environment(monkeypatch):
    monkeypatch.setenv("POUR_GYM_REPLAY_MB", "lots")
    with pytest.raises(ValueError, match="POUR_GYM_REPLAY_MB must be a number of MiB"):
        replay._bound_from_env()
    monkeypatch.setenv("POUR_GYM_REPLAY_MB", "-1")
    with pytest.raises(ValueError, match=">= 0"):
        replay._bound_from_env()
    monkeypatch.setenv("POUR_GYM_REPLAY_MB", "64")
    assert replay._bound_from_env() == 64.0


def test_the_grid_runs_pours_of_one_fill_together():
    specs = expand(load_grid())
    jobs = [(s, "p-controller", "particles") for s in specs]
    groups = fill_groups(jobs)
    assert sorted(j[0].seed for g in groups for j in g) == sorted(s.seed for s in specs)
    sizes = [len(g) for g in groups]
    assert sizes == sorted(sizes, reverse=True)

    def fill(s):  # the cup counts only when liquid is in it from the start
        pre = s.initial_cup_height_mm
        return (s.liquid, s.bottle, s.initial_volume_ml, pre, s.cup if pre > 0 else None)

    assert len(groups) == len({fill(s) for s in specs}) == 52
    assert any(len({j[0].cup for j in g}) == 3 for g in groups)
    # A pre-filled cup holds liquid near its walls from the start: no group across cups.
    pre = [replace(specs[0], initial_cup_height_mm=15.0, cup=c) for c in ("blue", "text")]
    assert len(fill_groups([(s, "p-controller", "particles") for s in pre])) == 2
    for g in groups:
        assert len({fill(j[0]) for j in g}) == 1
        assert [j[0] for j in g] == [s for s in specs if fill(s) == fill(g[0][0])]


def test_bad_bound_on_the_command_line_is_one_line_and_exit_2():
    import os
    import subprocess
    import sys

    env = {**os.environ, "POUR_GYM_REPLAY_MB": "lots"}
    cmd = [sys.executable, "-m", "pour_gym.commands.cli", "bench", "--part", "replay"]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert r.returncode == 2
    lines = [x for x in r.stderr.splitlines() if x.strip() and "pybullet build" not in x]
    assert len(lines) == 1 and "POUR_GYM_REPLAY_MB must be a number of MiB" in lines[0]
