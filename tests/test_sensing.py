"""Sensor geometry, Table 1 in simulation, perception accuracy, filter, determinism."""

import functools

import numpy as np
import pytest

from pour_gym.kalman import HeightFilter, load_params
from pour_gym.perception import LiquidHeightEstimator
from pour_gym.sensor import CameraConfig, RGBDSensor
from pour_gym.static import static_error
from pour_gym.world import PourWorld


def _settled(liquid, cup, height_mm):
    world = PourWorld(liquid, "small_opening", cup)
    world.reset(0.0, height_mm)
    world.liquid.advance([world.bottle_pose()] * 120, world.config.pbf.substep)
    return world


def _estimate(world, frames=10, seed=0):
    rng = np.random.default_rng(seed)
    props = world.liquid_props
    sensor = RGBDSensor(world.scene, props)
    est = LiquidHeightEstimator(props.refractive_index, props.transparent, world.cup.floor_z)
    view = world.liquid.view()
    est.find_cup(sensor.capture(view, rng, full=True), rng)
    ms = [est.measure(sensor.capture(view, rng)) for _ in range(frames)]
    return est, ms


def test_empty_scene_table_reprojects_to_zero():
    world = PourWorld("water", "small_opening", "blue")
    world.reset(0.0)
    sensor = RGBDSensor(world.scene, world.liquid_props)
    frame = sensor.capture(world.liquid.view(), np.random.default_rng(0), full=True)
    pts = frame.points_world()
    far = np.hypot(pts[:, 0], pts[:, 1]) > 0.08  # off the cup
    far &= np.hypot(pts[:, 0], pts[:, 1] - 0.14) > 0.12  # and off the bottle and gripper
    table = pts[far & (pts[:, 2] < 0.02)]
    assert len(table) > 10000
    assert abs(np.median(table[:, 2])) < 0.002
    assert np.percentile(np.abs(table[:, 2]), 95) < 0.006
    assert frame.depth.dtype == np.float32 and frame.rgb.dtype == np.uint8
    assert (frame.depth == 0).any()  # invalid pixels exist (shadows, edges) and are 0
    world.close()


@pytest.mark.parametrize("cup", ["blue", "text", "patterned"])
def test_cup_radius_found(cup):
    world = _settled("milk", cup, 30.0)
    est, ms = _estimate(world, frames=1)
    assert abs(est.cup.radius - world.cup.opening_radius) <= 0.002
    world.close()


@functools.lru_cache(maxsize=None)
def _table1(liquid):
    return static_error(liquid, 60.0, "blue", frames=200)


def test_table1_water():
    r = _table1("water")
    assert 15.0 <= r["raw_mean"] <= 22.0
    assert 56.0 <= r["mean"] <= 62.0
    assert abs(r["mean"] - r["true_mm"]) > 1e-3  # Eq. 1 approximates the traced sensor
    assert 0.05 <= r["std"] <= 1.0 and 0.05 <= r["raw_std"] <= 1.0
    assert r["std"] > 2.5 * r["raw_std"]  # Eq. 1 magnifies the noise
    assert 3.0 < r["factor"] < 4.5


def test_table1_milk():
    r = _table1("milk")
    assert 58.5 <= r["raw_mean"] <= 62.0
    assert 0.05 <= r["raw_std"] <= 1.0


@pytest.mark.parametrize("cup", ["blue", "text", "patterned"])
@pytest.mark.parametrize("height", [20.0, 45.0, 70.0])
def test_opaque_heights(cup, height):
    world = _settled("milk", cup, height)
    _, ms = _estimate(world, frames=5)
    truth = world.true_height_mm()
    assert all(m.detected for m in ms)
    assert abs(np.mean([m.height_mm for m in ms]) - truth) <= 2.0
    world.close()


@pytest.mark.parametrize("liquid", ["water", "olive_oil"])
@pytest.mark.parametrize("height", [30.0, 60.0])
def test_transparent_heights_after_eq1(liquid, height):
    world = _settled(liquid, "blue", height)
    _, ms = _estimate(world, frames=5)
    assert abs(np.mean([m.height_mm for m in ms]) - world.true_height_mm()) <= 4.0
    world.close()


def test_olive_oil_raw_differs_from_water():
    raws = {}
    for liq in ("water", "olive_oil"):
        world = _settled(liq, "blue", 50.0)
        _, ms = _estimate(world, frames=5)
        raws[liq] = np.mean([m.raw_mm for m in ms])
        world.close()
    assert raws["olive_oil"] > raws["water"] + 2.0  # higher n, less apparent depth loss


def test_empty_cup_reports_no_liquid():
    world = PourWorld("milk", "small_opening", "blue")
    world.reset(300.0)
    _, ms = _estimate(world, frames=5)
    assert not any(m.detected for m in ms)
    assert all(m.height_mm is None and m.raw_mm is None for m in ms)
    world.close()


def test_occluding_bottle_gives_height_or_honest_nothing():
    world = PourWorld("milk", "small_opening", "blue")
    world.reset(400.0, 40.0)
    rng = np.random.default_rng(3)
    props = world.liquid_props
    sensor = RGBDSensor(world.scene, props)
    est = LiquidHeightEstimator(props.refractive_index, props.transparent, world.cup.floor_z)
    est.find_cup(sensor.capture(world.liquid.view(), rng, full=True), rng)
    seen = 0
    while world.wrist_angle < np.radians(100):  # the neck passes over the cup and pours
        world.step(1.0)
        m = est.measure(sensor.capture(world.liquid.view(), rng))
        if m.detected:
            seen += 1
            assert abs(m.height_mm - world.true_height_mm()) < 8.0
    assert seen > 0
    world.close()


def test_same_seed_same_depth_image():
    world = _settled("water", "blue", 40.0)
    sensor = RGBDSensor(world.scene, world.liquid_props)
    view = world.liquid.view()
    a = sensor.capture(view, np.random.default_rng(5)).depth
    b = sensor.capture(view, np.random.default_rng(5)).depth
    c = sensor.capture(view, np.random.default_rng(6)).depth
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    world.close()


def test_noise_free_camera_is_quantised_only():
    world = _settled("milk", "blue", 40.0)
    sensor = RGBDSensor(world.scene, world.liquid_props, CameraConfig(noise=False))
    view = world.liquid.view()
    a = sensor.capture(view, np.random.default_rng(1)).depth
    b = sensor.capture(view, np.random.default_rng(2)).depth
    assert np.array_equal(a, b)
    world.close()


def test_kalman_filter_tracks_a_pour():
    from pour_gym.sensing import HeightSensing

    world = PourWorld("water", "small_opening", "blue")
    world.reset(350.0)
    rng = np.random.default_rng(0)
    sensing = HeightSensing(world)
    sensing.reset(rng)
    est, meas, truth, rate, true_rate = [], [], [], [], []
    prev = 0.0
    while world.time < 7.0:  # tilt to 97 deg, hold, tilt back at 3.5 s, settle
        up = world.time < 3.5
        world.step(1.0 if up and world.wrist_angle < np.radians(97) else (0.0 if up else -1.0))
        r = sensing.step(rng)
        h = world.true_height_mm()
        if r.valid:
            est.append(r.estimated_mm)
            meas.append(r.measured_mm)
            truth.append(h)
            rate.append(r.rate_mm_s)
            true_rate.append((h - prev) / world.control_dt)
        prev = h
    world.close()
    est, meas, truth = map(np.array, (est, meas, truth))
    assert len(est) > 15
    rms_f = np.sqrt(np.mean((est - truth) ** 2))
    rms_m = np.sqrt(np.mean((meas - truth) ** 2))
    assert rms_f < rms_m
    # The filtered rate follows the true rate (smoothed): strongly correlated, similar mean.
    rate, true_rate = np.array(rate[5:]), np.array(true_rate[5:])
    assert np.corrcoef(rate, np.convolve(true_rate, np.ones(3) / 3, "same"))[0, 1] > 0.5
    assert abs(rate.mean() - true_rate.mean()) < 0.35 * abs(true_rate.mean())


def test_kalman_parameters_fitted_per_class():
    t, o = load_params(True), load_params(False)
    assert t.r > o.r > 0  # Eq. 1 magnifies the transparent noise
    f = HeightFilter(o, 0.1)
    assert f.step(None) == (0.0, 0.0)
    assert f.step(10.0) == (10.0, 0.0)
