"""The reduced-order liquid: geometry, mass, pouring behaviour, agreement with the particles."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from helpers import after_flow, onset_angle, ramp_interval, scripted_pour

import pour_gym  # noqa: F401
from pour_gym.commands.pours import tilt_hold_back
from pour_gym.liquid.flow import FlowConfig, FlowLiquid, tank_table
from pour_gym.sim.world import PourWorld, WorldConfig
from pour_gym.world.catalog import BOTTLES

FLOW = WorldConfig(liquid_model="flow")


def _flow_pour(liquid, bottle, volume, angle_deg, hold_s, settle_s=2.5, cup="blue"):
    world = PourWorld(liquid, bottle, cup, FLOW)
    world.reset(volume)
    recs = tilt_hold_back(world, np.radians(angle_deg), hold_s, settle_s=settle_s)
    world.close()
    return recs


@pytest.mark.parametrize("name", sorted(BOTTLES))
def test_tank_table_upright_is_the_volume_function(name):
    bottle = BOTTLES[name]
    thetas, levels, vols = tank_table(bottle)
    assert thetas[0] == 0.0
    for ml in (50.0, 200.0, 500.0):
        level = np.interp(ml, vols[0], levels[0])
        height_mm = (level - bottle.floor_z) * 1e3
        assert height_mm == pytest.approx(bottle.height_mm(ml), abs=0.6)
    # Full at every tilt is the capacity.
    assert np.allclose(vols[:, -1], bottle.capacity_ml, rtol=2e-3)


def test_mass_conserved_every_step():
    world = PourWorld("water", "small_opening", "blue", FLOW)
    world.reset(400.0, 10.0)
    total = world.volumes().total_ml
    rng = np.random.default_rng(0)
    for _ in range(300):
        world.step(float(rng.uniform(-1.0, 1.0)))
        v = world.volumes()
        assert v.total_ml == pytest.approx(total, abs=1e-9)
        assert min(v.bottle_ml, v.flight_ml, v.cup_ml, v.spilled_ml) >= 0.0
    world.close()


@pytest.mark.heavy
def test_onset_angle_matches_the_particles():
    """The geometric onset (surface reaches the lip) under the same slow tilt as the particles."""
    for vol in (200.0, 500.0):
        world = PourWorld("water", "small_opening", "blue", FLOW)
        world.reset(vol)
        while world.wrist_angle < np.radians(55):
            world.step(1.0)
        while world.volumes().bottle_ml > vol - 1.0 and world.wrist_angle < np.radians(120):
            world.step(0.15)
        flow_deg = np.degrees(world.wrist_angle)
        world.close()
        assert flow_deg == pytest.approx(onset_angle(vol), abs=4.0), vol


def _delivery_time(recs, volume, ml):
    out = np.array([volume - r.volumes.bottle_ml for r in recs])
    assert out.max() >= ml, f"only {out.max():.1f} of {ml} ml left the bottle"
    k = int(np.argmax(out > 1.0))
    return (int(np.argmax(out >= ml)) - k) * (recs[1].t - recs[0].t)


def test_pouring_behaviour():
    water = _flow_pour("water", "small_opening", 400.0, 95.0, 2.5)
    wide = _flow_pour("water", "wide_opening", 400.0, 95.0, 2.5)
    oil = _flow_pour("olive_oil", "small_opening", 400.0, 95.0, 2.5)
    t_w, t_wide, t_oil = (_delivery_time(r, 400.0, 100.0) for r in (water, wide, oil))
    assert t_wide < 0.8 * t_w
    assert t_oil >= 1.3 * t_w
    stop, flying, cup = after_flow(water)
    # The bottle has stopped pouring; liquid in the air still arrives.
    assert flying > 0.1 and cup[stop + 2] > cup[stop]
    assert water[-1].volumes.flight_ml == 0.0
    assert cup[-10:].max() == cup[-10:].min()
    assert max(r.volumes.spilled_ml for r in water) == 0.0


def test_olive_oil_is_slower_from_its_first_ml_under_a_rising_tilt():
    """The fidelity issue's thin-flow measure: under 0.2 rad/s from upright (500 ml, small
    bottle), olive oil's time from the first ml to 40 ml in the cup against water's. Read every
    substep (240 Hz) it is 1.1496x; read at 10 and 20 Hz, 1.1520x and 1.1488x (the crossings
    interpolated between readings): the issue's 1.15x to two decimals, no more. The bound is
    the substep value less that spread between reading rates."""
    ratio = ramp_interval("olive_oil", "flow", True) / ramp_interval("water", "flow", True)
    assert ratio >= 1.1496 - 0.0032, ratio


@pytest.mark.heavy
@pytest.mark.parametrize(
    "liquid,bottle",
    [
        ("water", "small_opening"),
        ("olive_oil", "small_opening"),
        ("water", "wide_opening"),
    ],
)
def test_agrees_with_the_particles_on_held_out_pours(liquid, bottle):
    """Pours that ``pour-gym fit-flow`` did not see: the cup volume curves agree."""
    recs, _ = scripted_pour(liquid, bottle, 400.0, 95.0, 2.5)
    pbf = np.array([r.volumes.cup_ml for r in recs])
    flow = np.array([r.volumes.cup_ml for r in _flow_pour(liquid, bottle, 400.0, 95.0, 2.5)])
    n = min(len(pbf), len(flow))
    assert abs(len(pbf) - len(flow)) <= 2  # same script, same wrist
    final = pbf[-1]
    assert flow[-1] == pytest.approx(final, rel=0.15)
    rms = float(np.sqrt(np.mean((pbf[:n] - flow[:n]) ** 2)))
    assert rms <= 0.12 * final, (rms, final)


def _drive(liq, world, seconds_tilting=2.0, seconds=12.0):
    """Tilt at full speed, then hold, feeding ``liq`` the bottle poses of every substep."""
    cfg = world.config
    liq.reset(world.bottle_pose(), 400.0, liq.initial_cup_height_mm)
    for k in range(int(seconds / world.control_dt)):
        v = 1.0 if k * world.control_dt < seconds_tilting else 0.0
        liq.advance(world.scene.step(v, cfg.substeps), cfg.pbf.substep)
    return liq.volumes()


def test_spill_when_the_cup_is_missed_and_overflow():
    from pour_gym.world.transforms import Pose

    world = PourWorld("water", "wide_opening", "blue", FLOW)
    world.reset(0.0)
    base = world.liquid
    # The cup moved 30 cm away: everything poured is spilled.
    away = FlowLiquid(
        base.liquid, base.bottle, base.cup, Pose(np.array([0.3, 0.0, 0.0]), np.eye(3))
    )
    away.initial_cup_height_mm = 0.0
    v = _drive(away, world)
    assert v.cup_ml == 0.0 and v.spilled_ml > 300.0
    assert v.total_ml == pytest.approx(400.0, abs=1e-9)
    # A cup filled to 95 of its 100 mm overflows: it ends full and the rest is spilled.
    world.reset(0.0)
    full = FlowLiquid(base.liquid, base.bottle, base.cup, base.cup_pose)
    full.initial_cup_height_mm = 95.0
    v = _drive(full, world)
    assert v.cup_ml == pytest.approx(base.cup.capacity_ml)
    assert v.spilled_ml > 300.0
    assert v.total_ml == pytest.approx(400.0 + base.cup.volume_ml(95.0), abs=1e-9)
    world.close()


def test_pour_v0_with_flow_passes_checker_and_is_deterministic():
    kw = dict(
        liquid_model="flow",
        liquid="milk",
        bottle="small_opening",
        cup="blue",
        initial_volume_ml=300.0,
        target_height_mm=30.0,
    )
    env = gym.make("Pour-v1", **kw)
    gym_check_env(env.unwrapped, skip_render_check=True)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=5)
        trace = [obs.tobytes()]
        for k in range(40):
            obs, r, *_ = env.step(np.array([1.0 if k < 25 else -1.0], np.float32))
            trace.append(obs.tobytes() + repr(r).encode())
        runs.append(trace)
    assert runs[0] == runs[1]
    assert env.unwrapped.world.true_height_mm() > 5.0
    env.close()


def test_bad_liquid_model_and_config():
    with pytest.raises(ValueError, match="valid: particles, flow"):
        gym.make("Pour-v1", liquid_model="sph")
    with pytest.raises(ValueError, match="discharge"):
        FlowConfig(discharge=-1.0)
    world = PourWorld("water", "small_opening", "blue", FLOW)
    with pytest.raises(ValueError, match="initial_volume_ml must be in"):
        world.reset(5000.0)
    world.close()


def test_fitted_constants_are_loaded():
    cfg = FlowConfig.fitted()
    assert cfg != FlowConfig()  # flow.yml exists and differs from the placeholders
    assert 0.1 < cfg.discharge < 1.5 and cfg.lag_s < 1.0


def test_a_missing_fitted_constants_file_is_an_error_naming_it(monkeypatch):
    """Without flow.yml the flow liquid is not built unfitted (crater gain 0): the env says
    which file is missing."""
    import pour_gym.liquid.flow as flow

    monkeypatch.setattr(flow, "FLOW_FILE", "no_such_flow.yml")
    with pytest.raises(FileNotFoundError, match="pour_gym/data/no_such_flow.yml"):
        FlowConfig.fitted()
    with pytest.raises(FileNotFoundError, match="fitted constants"):
        gym.make("Pour-v1", liquid_model="flow")


def test_fit_flow_recovers_known_constants(tmp_path):
    """Recordings made by the reduced model itself with known constants are fitted back."""
    from pour_gym.commands.fit_flow import fit, load_recordings, record, save_recordings

    truth = FlowConfig(discharge=0.45, viscous_drag=0.02, lag_s=0.05)
    cfg = WorldConfig(liquid_model="flow", flow=truth)
    recs = [
        record("water", "small_opening", 350.0, 100.0, 1.0, cfg, settle_s=1.0),
        record("olive_oil", "wide_opening", 300.0, 95.0, 1.0, cfg, settle_s=1.0),
    ]
    save_recordings(recs, tmp_path / "rec.npz")
    loaded = load_recordings(tmp_path / "rec.npz", recs[0]["cup_pose"])
    assert np.array_equal(loaded[1]["cup_ml"], recs[1]["cup_ml"])
    best, rms = fit(loaded)
    assert best.discharge == pytest.approx(truth.discharge, rel=0.05)
    assert best.viscous_drag == pytest.approx(truth.viscous_drag, rel=0.2)
    assert best.lag_s == pytest.approx(truth.lag_s, rel=0.3)
    assert max(rms.values()) < 1.0  # ml


@pytest.mark.parametrize(
    "liquid, bottle, cup, volume, angle",
    [
        ("water", "small_opening", "blue", 400.0, 100.0),
        ("olive_oil", "wide_opening", "text", 300.0, 95.0),
    ],
)
def test_compiled_step_is_the_reference_step(liquid, bottle, cup, volume, angle):
    curves = []
    for compiled in (True, False):
        cfg = WorldConfig(liquid_model="flow", flow=FlowConfig.fitted(compiled=compiled))
        world = PourWorld(liquid, bottle, cup, cfg)
        world.reset(volume)
        recs = tilt_hold_back(world, np.radians(angle), 2.0)
        curves.append(np.array([r.volumes.cup_ml for r in recs]))
        world.close()
    a, b = curves
    assert len(a) == len(b) and a[-1] > 50.0
    assert np.max(np.abs(a - b)) <= 0.01 * a[-1]
