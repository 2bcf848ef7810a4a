"""The particle liquid: mass bookkeeping, no leaks, ground truth, bad input."""

import numpy as np
import pytest
from helpers import scripted_pour

from pour_gym import LIQUIDS, Liquid, get_bottle, get_cup, get_liquid
from pour_gym.liquid import replay
from pour_gym.liquid.particles import ParticleLiquid, PBFConfig
from pour_gym.sim.world import PourWorld
from pour_gym.world.transforms import Pose

BOTTLE_ASIDE = Pose(np.array([0.0, 0.3, 0.08]), np.eye(3))


def _check_mass(v, total):
    s = v.bottle_ml + v.flight_ml + v.cup_ml + v.spilled_ml
    assert abs(s - total) <= 1e-9
    assert v.total_ml == pytest.approx(total, abs=1e-9)


@pytest.mark.heavy
def test_mass_conserved_over_a_whole_pour():
    recs, (x, _) = scripted_pour("water", "small_opening", 400.0, 100.0, 2.5)
    assert recs[-1].volumes.cup_ml > 150  # it really poured
    for r in recs:
        _check_mass(r.volumes, 400.0)
    assert np.isfinite(x).all()


def _random_wrist(n_steps, volume, seed):
    world = PourWorld("water", "small_opening", "blue")
    world.reset(volume)
    rng = np.random.default_rng(seed)
    for _ in range(n_steps):
        world.step(float(rng.uniform(-1, 1)))
        _check_mass(world.volumes(), volume)
        assert np.isfinite(world.liquid.positions()).all()
    angle = world.wrist_angle
    world.close()
    return angle


@pytest.mark.heavy
def test_mass_conserved_under_random_wrist_velocities():
    _random_wrist(100, 300.0, seed=1)


@pytest.mark.slow
def test_mass_conserved_over_1000_random_steps():
    _random_wrist(1000, 300.0, seed=2)


def _inside_or_above(liquid, container, pose):
    loc = pose.inverse_apply(liquid.positions())
    rho = np.hypot(loc[:, 0], loc[:, 1])
    in_cav = container.in_cavity(rho, loc[:, 2])
    above = (loc[:, 2] > container.rim_z) & (rho < container.opening_radius)
    return in_cav | above


@pytest.mark.parametrize("seconds", [pytest.param(10.0, marks=pytest.mark.slow), 3.0])
def test_full_cup_does_not_leak(seconds):
    cup = get_cup("text")
    liq = ParticleLiquid(get_liquid("water"), get_bottle("small_opening"), cup, Pose.identity())
    liq.reset(BOTTLE_ASIDE, 0.0, 90.0)
    n = liq.n
    steps = int(seconds / liq.config.substep)
    for _ in range(0, steps, 240):
        liq.advance([BOTTLE_ASIDE] * 240, liq.config.substep)
        assert _inside_or_above(liq, cup, Pose.identity()).all()
    v = liq.volumes()
    assert v.cup_ml == pytest.approx(n * liq.particle_volume_ml)
    assert v.spilled_ml == 0.0


@pytest.mark.heavy
def test_shaken_upright_bottle_does_not_leak():
    world = PourWorld("water", "small_opening", "blue")
    world.reset(300.0)
    rng = np.random.default_rng(7)
    for _ in range(80):
        # Random wrist motion that stays well short of the ~86 deg onset of 300 ml.
        cmd = float(rng.uniform(-1, 1)) if world.wrist_angle < np.radians(40) else -1.0
        world.step(cmd)
        assert _inside_or_above(world.liquid, world.bottle, world.bottle_pose()).all()
        assert world.volumes().bottle_ml == pytest.approx(300.0)
    world.close()


@pytest.mark.parametrize("cup_name", ["blue", "text", "patterned"])
@pytest.mark.parametrize("height_mm", [20.0, 60.0])
def test_settled_surface_matches_volume_height_function(cup_name, height_mm):
    cup = get_cup(cup_name)
    liq = ParticleLiquid(
        get_liquid("water"),
        get_bottle("small_opening"),
        cup,
        Pose.identity(),
        PBFConfig(settle_time=0.0),
    )
    liq.reset(BOTTLE_ASIDE, 0.0, height_mm)
    liq.advance([BOTTLE_ASIDE] * 360, liq.config.substep)
    truth = liq.true_cup_height_mm()
    assert truth == pytest.approx(height_mm, abs=0.2)  # pre-fill rounds to whole particles
    assert abs(liq.cup_surface_mm() - truth) <= 2.0


@pytest.mark.heavy
def test_same_inputs_same_liquid():
    out = []
    with replay.CACHE.off():  # each run solved, not the second replayed from the first
        for _ in range(2):
            world = PourWorld("water", "small_opening", "blue")
            world.reset(250.0)
            for k in range(25):
                world.step(1.0 if k < 20 else -1.0)
            out.append(world.liquid.positions())
            world.close()
    assert np.array_equal(out[0], out[1])


def test_bad_input_errors():
    with pytest.raises(ValueError, match="carbonated_water, milk, olive_oil, orange_juice, water"):
        PourWorld("honey")
    with pytest.raises(ValueError, match="small_opening, wide_opening"):
        PourWorld("water", "jar")
    with pytest.raises(ValueError, match="blue, patterned, text"):
        PourWorld("water", "small_opening", "mug")
    world = PourWorld()
    with pytest.raises(ValueError, match=r"initial_volume_ml must be in \[0, 671\]"):
        world.reset(900.0)
    with pytest.raises(ValueError, match="initial_volume_ml"):
        world.reset(-1.0)
    with pytest.raises(ValueError, match=r"initial_cup_height_mm must be in \[0, 100\)"):
        world.reset(300.0, 120.0)
    world.close()
    with pytest.raises(ValueError, match="spacing"):
        PBFConfig(spacing=0.5)


def test_custom_liquid():
    honey_like = Liquid(
        "syrup", density=1300.0, viscosity=2.0, refractive_index=1.49, transparent=True
    )
    assert get_liquid(honey_like) is honey_like
    assert set(LIQUIDS) == {"water", "carbonated_water", "olive_oil", "milk", "orange_juice"}
    with pytest.raises(ValueError, match="viscosity"):
        Liquid("bad", 1000.0, -1.0, 1.33, True)


def _in_wall(container, pose, pts):
    """Points inside a container's wall material (between the skins, or in its bottom)."""
    loc = pose.inverse_apply(pts)
    rho, z = np.hypot(loc[:, 0], loc[:, 1]), loc[:, 2]
    h = z - container.bottom_thickness
    inside_h = (h >= 0) & (h <= container.inner_height)
    skin = inside_h & (rho > container.inner_radius(h)) & (rho < container.outer_radius(h))
    bottom = (z >= 0) & (z < container.bottom_thickness) & (rho < container.outer_radius(0.0))
    return skin | bottom


@pytest.mark.heavy
def test_region_labels_match_an_independent_geometric_test_mid_pour():
    """The four regions are counts of labels, so their sum is exact by construction; here the
    labels are checked against the positions, and no particle sits inside wall material."""
    world = PourWorld("water", "small_opening", "blue")
    world.reset(350.0)
    checked = 0
    for k in range(60):
        world.step(1.0 if world.wrist_angle < np.radians(105) else 0.0)
        if k % 10:
            continue
        x, reg = world.liquid.positions(), world.liquid.regions()
        bp, cp = world.bottle_pose(), world.scene.cup_pose
        in_b, in_c = (
            _inside_or_above(world.liquid, c, p) for c, p in ((world.bottle, bp), (world.cup, cp))
        )
        cav_b = world.bottle.in_cavity(*_rho_z(bp, x))
        cav_c = world.cup.in_cavity(*_rho_z(cp, x))
        assert np.all(cav_b[reg == 0]) and np.all(cav_c[reg == 2])
        flight = reg == 1
        assert not np.any((cav_b | cav_c)[flight])
        sp = x[reg == 3]  # spilled: down on the table outside the cup, or out of the scene
        assert np.all((sp[:, 2] < 0.004) | (np.abs(sp[:, :2]).max(axis=1) > 1.0))
        walls = _in_wall(world.bottle, bp, x) | _in_wall(world.cup, cp, x)
        assert walls.sum() == 0, f"{walls.sum()} particles inside wall material"
        assert in_b.any() and (in_b | in_c).mean() > 0.5
        checked += 1
    assert world.volumes().flight_ml + world.volumes().cup_ml > 20.0  # it was pouring
    assert checked == 6
    world.close()


def _rho_z(pose, pts):
    loc = pose.inverse_apply(pts)
    return np.hypot(loc[:, 0], loc[:, 1]), loc[:, 2]


def _mid_pour(config=None, steps=12):
    from pour_gym.sim.world import WorldConfig

    world = PourWorld("water", "small_opening", "patterned", WorldConfig(pbf=config or PBFConfig()))
    world.reset(350.0)
    for _ in range(steps):
        world.step(1.0)  # a stream on its way, liquid in both containers soon
    return world


def _pairs_by_brute_force(pts, h):
    pairs = set()
    for a in range(0, len(pts), 256):  # blocks of rows: bounded memory
        d2 = ((pts[a : a + 256, None, :] - pts[None, :, :]) ** 2).sum(-1)
        i, j = np.nonzero(d2 < h * h)
        pairs.update((int(u) + a, int(v)) for u, v in zip(i, j, strict=True) if u + a < v)
    return pairs


def test_solver_pairs_are_every_close_pair_once_on_both_cell_lists():
    """The dense grid's forward scan and the halved hashed cell list (a droplet far away) give
    every pair closer than the kernel radius, each once: what a brute-force test finds."""
    from pour_gym.liquid import pbf_kernels as K

    world = _mid_pour()
    liq = world.liquid
    x = liq.positions()
    x[5] += [3.0, 0.0, 0.0]  # a droplet far away: the box is too large, the hashed list runs
    for pts in (liq.positions(), x):
        n = len(pts)
        act = np.arange(n, dtype=np.int64)
        size = 1 << int(np.ceil(np.log2(2 * n)))
        nb = np.zeros((n, K.MAX_NEIGHBOURS), np.int64)
        nbc = np.zeros(n, np.int64)
        ints = (np.empty(n, np.int64) for _ in range(3))
        scratch = (np.zeros(size + 1, np.int64), *ints)
        pi = np.empty(n * K.MAX_NEIGHBOURS + 1, np.uint32)
        pj = np.empty_like(pi)
        poff = np.empty(n + 1, np.uint64)
        order = np.empty(n, np.int64)
        q = K._build_pairs(pts, act, n, liq.h, size, nb, nbc, *scratch, pi, pj, poff, order, 1)
        assert sorted(order.tolist()) == list(range(n))  # every particle once
        # Pairs are positions in `order`: position s's partners are pj[poff[s]:poff[s + 1]],
        # later in the order and ascending (what the solver's per-particle sums rely on).
        assert poff[0] == 0 and poff[n] == q and np.all(np.diff(poff.astype(np.int64)) >= 0)
        first = np.repeat(np.arange(n), np.diff(poff.astype(np.int64)))
        assert np.all(pj[:q] > first)
        assert all(
            np.all(np.diff(pj[poff[s] : poff[s + 1]].astype(np.int64)) > 0) for s in range(n)
        )
        a, b = order[first].tolist(), order[pj[:q]].tolist()
        got = [(min(u, v), max(u, v)) for u, v in zip(a, b, strict=True)]
        assert len(got) == len(set(got))  # each pair once
        want = _pairs_by_brute_force(pts, liq.h)
        assert set(got) == want and len(want) > 10 * n / 2
        # Built in chunks (the solver's threads): the same pairs in the same order.
        for chunks in (2, 3):
            pj_c = np.full(n * K.MAX_NEIGHBOURS + chunks, 7, np.uint32)
            poff_c, order_c = np.empty_like(poff), np.empty_like(order)
            q_c = K._build_pairs(
                pts, act, n, liq.h, size, nb, nbc, *scratch, pi, pj_c, poff_c, order_c, chunks
            )
            assert q_c == q and np.array_equal(pj_c[:q], pj[:q])
            assert np.array_equal(poff_c, poff) and np.array_equal(order_c, order)
    world.close()


def test_pair_terms_of_a_block_are_each_pairs_own_and_none_out_of_reach():
    """The solver's kernel terms computed a block at a time (vectorised, every pair evaluated and
    the unused dropped) equal each pair's terms computed alone, to the bit; a pair out of the
    kernel's reach or coincident gives none."""
    import math

    from pour_gym.liquid import pbf_kernels as K

    rng = np.random.default_rng(0)
    h, rho0, scorr_k = 0.005, 1.3e7, 1e-3
    h2 = h * h
    poly6 = 315.0 / (64.0 * math.pi * h**9)
    spiky = -45.0 / (math.pi * h**6)
    inv_wq = 1.0 / (h2 - (0.2 * h) ** 2) ** 3
    n = 301  # not a multiple of the vector width: the loop's tail too
    d = rng.uniform(-1.2 * h, 1.2 * h, (n, 3))
    d[::7] = 0.0  # coincident pairs
    blk = np.zeros((10, n + 7))
    blk[0:3, :n] = d.T
    blk[3, :n] = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]
    K._pair_terms(blk, n, h, h2, poly6, spiky, rho0, inv_wq, scorr_k)
    near = far = 0
    for k in range(n):
        r2 = blk[3, k]
        if r2 < h2 and r2 >= 1e-24:
            near += 1
            u = h2 - r2
            u3 = u * u * u
            r = math.sqrt(r2)
            w = spiky * ((h - r) * (h - r)) / r / rho0
            wr = u3 * inv_wq
            want = (poly6 * u3, w * w * r2, w * d[k, 0], w * d[k, 1], w * d[k, 2])
            want += (-scorr_k * wr * wr * wr * wr,)
            assert tuple(blk[4:10, k]) == want, k
        else:
            far += 1
            assert np.all(blk[6:10, k] == 0.0), k
    assert near > 50 and far > 50


@pytest.mark.heavy
def test_wall_test_skip_changes_nothing():
    """Particles out of the walls' reach skip the iterations' wall tests: the pour is the same
    to the bit as with every test run (wall_skip_margin=0)."""
    runs = []
    for margin in (1.0, 0.0):
        world = _mid_pour(PBFConfig(wall_skip_margin=margin), steps=20)
        runs.append((world.liquid.positions(), world.volumes()))
        world.close()
    assert np.array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1] and runs[0][1].cup_ml > 0


@pytest.mark.parametrize("model", ["flow", "particles"])
def test_volumes_and_height_kept_per_step_follow_every_step_and_reset(model):
    """``volumes()`` and the cup's height are computed once per state and kept: read at every
    step of a pour and after a new reset, they are those of the state then."""
    from pour_gym.sim.world import WorldConfig

    world = PourWorld("water", "wide_opening", "blue", WorldConfig(liquid_model=model))
    world.reset(450.0, 0.0)
    liq = world.liquid
    assert liq.volumes().bottle_ml == pytest.approx(450.0)
    cup = []
    for _ in range(40):
        world.step(world.scene.wrist.max_speed)
        v = liq.volumes()
        assert v == liq._volumes()
        assert liq.true_cup_height_mm() == float(world.cup.height_mm(v.cup_ml))
        cup.append(v.cup_ml)
    assert cup[-1] > cup[0] + 20.0  # it poured: every read above saw a new state
    world.reset(300.0, 20.0)
    v = liq.volumes()
    assert v == liq._volumes() and v.bottle_ml == pytest.approx(300.0, abs=1.0)
    assert liq.true_cup_height_mm() == pytest.approx(20.0, abs=1.0)
    world.close()


#: One pour's cup volume per control step, printed as JSON (run in a fresh process, where
#: POUR_GYM_THREADS takes effect before numba starts).
_CURVE = """
import json, numpy as np
from pour_gym.commands.pours import tilt_hold_back
from pour_gym.liquid import replay
from pour_gym.sim.world import PourWorld, WorldConfig
w = PourWorld("water", "small_opening", "blue", WorldConfig(liquid_model="particles"))
w.reset(400.0)
with replay.CACHE.off():
    recs = tilt_hold_back(w, np.radians(100), 2.5)
print(json.dumps([w.liquid.config.threads] + [r.volumes.cup_ml for r in recs]))
"""


def _curve(threads: str) -> list[float]:
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    env["POUR_GYM_THREADS"] = threads
    out = subprocess.run(
        [sys.executable, "-c", _CURVE], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.heavy
def test_the_solver_on_two_threads_pours_the_one_threads_cup_volume_curve():
    """``POUR_GYM_THREADS=2`` sums the solver's pairs in two chunks at once, in another order:
    the pour's bits differ, its cup volume stays within 2 ml (under 1 % of the ~245 ml poured)
    of the one-thread pour's at every control step of a 100 deg tilt, hold and back."""
    one, two = _curve("1"), _curve("2")
    assert one[0] == 1 and two[0] == 2  # the variable reached the solver
    a, b = np.array(one[1:]), np.array(two[1:])
    assert len(a) == len(b) and a[-1] > 200.0
    assert not np.array_equal(a, b)  # two chunks did run (other bits)
    assert np.max(np.abs(a - b)) < 2.0


def test_bad_solver_threads_are_one_clear_error(monkeypatch):
    with pytest.raises(ValueError, match="threads must be >= 1"):
        PBFConfig(threads=0)
    monkeypatch.setenv("POUR_GYM_THREADS", "two")
    with pytest.raises(ValueError, match="POUR_GYM_THREADS must be a whole number"):
        PBFConfig()
    monkeypatch.delenv("POUR_GYM_THREADS")
    # This process's numba started with one thread (pour_gym's default).
    with pytest.raises(ValueError, match="set NUMBA_NUM_THREADS=2 before importing"):
        ParticleLiquid(
            get_liquid("water"), get_bottle("small_opening"), get_cup("blue"), Pose.identity(),
            PBFConfig(threads=2),
        )  # fmt: skip
