"""Sensor geometry, Table 1 in simulation, perception accuracy, filter, determinism."""

import dataclasses
import functools

import numpy as np
import pytest

from pour_gym.commands.static import static_error
from pour_gym.sensing.camera import CameraConfig, RGBDSensor
from pour_gym.sensing.kalman import HeightFilter, load_params
from pour_gym.sensing.perception import LiquidHeightEstimator
from pour_gym.sim.world import PourWorld
from pour_gym.world.catalog import get_cup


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


@functools.cache
def _table1(liquid):
    return static_error(liquid, 60.0, "blue", frames=200)


def test_table1_water():
    r = _table1("water")
    assert r["detected"] == 200  # every frame measured, none dropped silently
    # The corrected mean is the raw mean through Eq. 1's factor (per frame, nearly constant).
    assert r["mean"] == pytest.approx(r["factor"] * r["raw_mean"], rel=0.01)
    assert 15.0 <= r["raw_mean"] <= 22.0
    assert 56.0 <= r["mean"] <= 62.0
    assert abs(r["mean"] - r["true_mm"]) > 1e-3  # Eq. 1 approximates the traced sensor
    assert 0.05 <= r["std"] <= 1.0 and 0.05 <= r["raw_std"] <= 1.0
    assert r["std"] > 2.5 * r["raw_std"]  # Eq. 1 magnifies the noise
    assert 3.0 < r["factor"] < 4.5


def test_table1_milk():
    r = _table1("milk")
    assert r["detected"] == 200
    assert r["mean"] == r["raw_mean"]  # no Eq. 1 for an opaque liquid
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
    seen, occluded = 0, 0
    d0 = sensor.capture(world.liquid.view(), rng).depth
    while world.wrist_angle < np.radians(100):  # the neck passes over the cup and pours
        world.step(1.0)
        view = world.liquid.view()
        # The frame without the stream: the stream falling into the cup is measured as the
        # liquid it is (tests/test_surface.py); here the bottle is the occluder under test.
        frame = sensor.capture(dataclasses.replace(view, stream=view.stream[:0]), rng)
        m = est.measure(frame)
        # Occluded: the bottle covers (is 2 cm nearer than) part of what was seen upright.
        d = frame.depth
        covered = np.mean((d > 0) & (d0 > 0) & (d < d0 - 0.02)) > 0.02
        occluded += covered
        if m.detected:
            seen += 1
            assert abs(m.height_mm - world.true_height_mm()) < (2.0 if covered else 8.0)
    assert seen > 0 and occluded > 0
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


@pytest.mark.parametrize("renderer", ["raycast", "tinyrenderer"])
def test_noise_free_camera_is_quantised_only(renderer):
    world = _settled("milk", "blue", 40.0)
    cfg = CameraConfig(noise=False, renderer=renderer)
    sensor = RGBDSensor(world.scene, world.liquid_props, cfg)
    view = world.liquid.view()
    a = sensor.capture(view, np.random.default_rng(1)).depth
    valid = a > 0
    assert valid.mean() > 0.5
    fb = cfg.focal_px * cfg.baseline
    steps = fb / a[valid] / cfg.subpixel
    assert np.allclose(steps, np.round(steps), atol=1e-3)  # a whole number of 1/8 px
    # ...and the step nearest the true depth of the (opaque, settled) scene: the table far from
    # the cup reads its exact depth along each pixel's ray.
    rays = sensor._pixel_rays(sensor.crop)
    true_table = -sensor.C[2] / rays[..., 2]  # depth of the plane z = 0
    corner = (slice(0, 5), slice(0, 5))
    q = fb / (np.round(fb / true_table[corner] / cfg.subpixel) * cfg.subpixel)
    assert np.abs(a[corner] - q).max() < 2.5e-3  # within one step (the renderer's sampling)
    world.close()


def test_kalman_filter_tracks_a_pour():
    from pour_gym.commands.fit_kalman import record_pour

    # A pour unlike the fitting recordings: other volume, angle, hold and seed.
    meas, truth = record_pour("water", 380.0, 95.0, 2.0, seed=21)
    f = HeightFilter(load_params(True), 0.1)
    est, rate = [], []
    for m in meas:
        h, r = f.step(m)
        est.append(h if f.initialized else np.nan)
        rate.append(r)
    est, truth, rate = np.array(est), np.array(truth), np.array(rate)
    m = np.array([np.nan if x is None else x for x in meas])
    both = np.isfinite(m) & np.isfinite(est)
    assert both.sum() > 20
    rms_f = np.sqrt(np.mean((est[both] - truth[both]) ** 2))
    rms_m = np.sqrt(np.mean((m[both] - truth[both]) ** 2))
    assert rms_f < rms_m
    # The filtered rate follows the true rate: strongly correlated, rising then back to ~0.
    true_rate = np.gradient(truth, 0.1)
    sel = np.isfinite(est)
    assert np.corrcoef(rate[sel], true_rate[sel])[0, 1] > 0.7
    assert abs(rate[-1]) < 2.0


def test_kalman_parameters_fitted_per_class():
    from importlib import resources

    import yaml

    t, o = load_params(True), load_params(False)
    assert t.r > 0 and o.r > 0 and t != o
    # The packaged fit: the filter beats the raw readings on its recordings, in both classes.
    fit = yaml.safe_load(resources.files("pour_gym.data").joinpath("kalman.yml").read_text())
    for cls in ("transparent", "opaque"):
        assert fit[cls]["filtered_rms_mm"] < fit[cls]["measurement_rms_mm"]
    f = HeightFilter(o, 0.1)
    assert f.step(None) == (0.0, 0.0)
    assert f.step(10.0) == (10.0, 0.0)


def test_kalman_filter_starts_its_rate_from_its_first_two_readings():
    """Two-point differencing: the first reading sets the height, the second the height and the
    rate (their difference over the time between them, a missed frame counted), with the
    covariance of that estimate; after that the filter predicts and updates."""
    p = load_params(True)
    f = HeightFilter(p, 0.1)
    assert f.step(None) == (0.0, 0.0)
    assert f.step(4.0) == (4.0, 0.0) and not f.initialized
    f.step(None)  # a frame with no height
    h, rate = f.step(5.0)
    assert f.initialized and h == 5.0 and rate == pytest.approx(1.0 / 0.2)
    t = 0.2
    np.testing.assert_allclose(f.kf.P, [[p.r, p.r / t], [p.r / t, 2 * p.r / t**2]])
    h2, _ = f.step(None)
    assert h2 == pytest.approx(5.0 + 0.1 * rate)  # predicted on at the rate


@pytest.mark.parametrize("cup", ["blue", "text", "patterned"])
@pytest.mark.parametrize("liquid", ["water", "milk"])
def test_ray_caster_agrees_with_tinyrenderer(cup, liquid):
    """The fast crop (analytic ray caster + compiled device model) against TinyRenderer + the
    numpy device model, noise off, bottle upright and over the cup."""
    from pour_gym.sim.world import WorldConfig

    world = PourWorld(liquid, "small_opening", cup, WorldConfig(liquid_model="flow"))
    world.reset(400.0, 30.0)
    fast = RGBDSensor(world.scene, world.liquid_props, CameraConfig(noise=False))
    ref = RGBDSensor(
        world.scene, world.liquid_props, CameraConfig(noise=False, renderer="tinyrenderer")
    )
    seen_bottle = False
    for angle in (0.0, 1.4, 1.8, 2.2):
        world.scene.reset(angle)
        view = world.liquid.view()
        a = fast.capture(view, np.random.default_rng(0)).depth
        b = ref.capture(view, np.random.default_rng(0)).depth
        assert np.mean((a > 0) != (b > 0)) < 0.02
        both = (a > 0) & (b > 0)
        diff = np.abs(a[both] - b[both])
        # Within 1 mm, but for pixels whose sub-millimetre difference (mesh facets) crosses a
        # 1/8 px disparity step: those differ by exactly one step (< 2 mm here).
        assert np.mean(diff <= 1e-3) > 0.95
        assert diff.max() < 2.0e-3
        if angle == 0.0:
            upright = b
        else:  # the bottle is in the crop: it changes what is seen
            seen_bottle |= bool(np.mean(b != upright) > 0.01)
    world.close()
    assert seen_bottle


def test_compiled_device_model_is_the_numpy_one_on_a_full_frame():
    world = _settled("water", "blue", 40.0)
    a = RGBDSensor(world.scene, world.liquid_props)
    b = RGBDSensor(world.scene, world.liquid_props, CameraConfig(renderer="tinyrenderer"))
    view = world.liquid.view()
    fa = a.capture(view, np.random.default_rng(3), full=True)
    fb = b.capture(view, np.random.default_rng(3), full=True)
    assert np.mean(fa.depth == fb.depth) > 0.999


def _flow_world(liquid, cup, pre_mm=30.0, volume=400.0):
    from pour_gym.sim.world import WorldConfig

    world = PourWorld(liquid, "small_opening", cup, WorldConfig(liquid_model="flow"))
    world.reset(volume, pre_mm)
    return world


@pytest.mark.parametrize("liquid", ["water", "milk"])
@pytest.mark.parametrize("cup", ["text", "patterned"])
def test_per_step_window_measures_what_the_whole_crop_does(liquid, cup):
    """The per-step capture covers only the liquid region (and the device model's reach): with
    the noise off it measures exactly what the whole crop gives, the bottle upright and over
    the cup; with noise, the same distribution."""
    from pour_gym.sensing.height import HeightSensing

    world = _flow_world(liquid, cup)
    sensing = HeightSensing(world, camera=CameraConfig(noise=False))
    sensing.reset(np.random.default_rng(0))
    win, crop = sensing._window, sensing.sensor.crop
    assert win.width * win.height < 0.8 * crop.width * crop.height
    for angle in (0.0, 1.9):
        world.scene.reset(angle)
        view = world.liquid.view()
        a = sensing.estimator.measure(sensing.sensor.capture(view, None, window=win))
        b = sensing.estimator.measure(sensing.sensor.capture(view, None))
        assert a.n_points == b.n_points > 30
        assert a.raw_mm == b.raw_mm and a.alpha_rad == b.alpha_rad
    world.scene.reset(0.0)
    noisy = HeightSensing(world)
    rng = np.random.default_rng(1)
    noisy.reset(rng)
    view = world.liquid.view()
    heights = {
        w: [
            noisy.estimator.measure(noisy.sensor.capture(view, rng, window=w)).height_mm
            for _ in range(80)
        ]
        for w in (noisy._window, noisy.sensor.crop)
    }
    (ha, hb) = (np.array(h, float) for h in heights.values())
    se = np.hypot(ha.std(), hb.std()) / np.sqrt(80)
    assert abs(ha.mean() - hb.mean()) < 4 * se + 0.05
    assert 0.7 < ha.std() / hb.std() < 1.4
    world.close()


@pytest.mark.parametrize("liquid", ["water", "milk"])
def test_compiled_liquid_compositing_is_the_numpy_one(liquid):
    world = _flow_world(liquid, "blue", 40.0)
    s = RGBDSensor(world.scene, world.liquid_props, CameraConfig(noise=False))
    win = s.crop
    rays = s._rays_of(win)
    zs = world.liquid.view().surface_z
    base = s._cast(win, s._rays_of(win, -0.5, 0.5), rays)
    out = []
    for fn in (s._surface_compiled, s._surface):
        rgb, z, normal = (a.copy() for a in base)
        disp = np.zeros_like(z)
        s._trace_cache.clear()
        fn(zs, win, rays, z, normal, rgb, disp)
        out.append((rgb, z, normal, disp))
    (ra, za, na, da), (rb, zb, nb_, db) = out
    assert not np.array_equal(za if liquid == "milk" else da, base[1] * 0)  # the liquid is drawn
    np.testing.assert_allclose(za, zb, rtol=0, atol=1e-12)
    np.testing.assert_allclose(na, nb_, rtol=0, atol=1e-12)
    np.testing.assert_allclose(da, db, rtol=0, atol=1e-9)
    assert np.abs(ra.astype(int) - rb.astype(int)).max() <= 1
    if liquid == "water":
        assert np.count_nonzero(da) > 500  # refracted pixels
    world.close()


def _stream_frame(liquid: str, radius_m: float):
    """A noise-free crop of the empty blue cup with one straight, vertical stream of
    ``radius_m`` falling through the middle of the cup, and the crop without it, at pixels
    along the stream's image axis; their axis points' depths, m; the stream's width, px; the
    rays' vertical component."""
    from pour_gym.liquid.base import LiquidView

    world = _flow_world(liquid, "blue", 0.0)
    s = RGBDSensor(world.scene, world.liquid_props, CameraConfig(noise=False))
    cp = world.scene.cup_pose.position
    top, bottom = cp[2] + 0.20, cp[2] + world.cup.floor_z + 0.002
    zs = np.linspace(bottom, top, 40)
    half = 0.5 * (zs[1] - zs[0])
    stream = np.column_stack([np.full(40, cp[0]), np.full(40, cp[1]), zs])
    view = LiquidView(None, stream, 0.0025, None, np.full(40, radius_m),
                      np.tile([0.0, 0.0, half], (40, 1)))  # fmt: skip
    bare = LiquidView(None, np.zeros((0, 3)), 0.0025)
    rng = np.random.default_rng(0)
    with_stream = s.capture(view, rng).depth
    without = s.capture(bare, rng).depth
    # The stream's axis on the image, between the rim and the floor (inside the cup).
    pts = np.column_stack([np.full(12, cp[0]), np.full(12, cp[1]),
                           np.linspace(cp[2] + 0.03, cp[2] + 0.06, 12)])  # fmt: skip
    u, v, d = s.project(pts)
    ij = (np.round(v).astype(int) - s.crop.v0, np.round(u).astype(int) - s.crop.u0)
    width_px = 2 * radius_m * s.config.focal_px / d.mean()
    ray = pts - s.C
    world.close()
    return with_stream[ij], without[ij], d, width_px, ray[:, 2] / np.linalg.norm(ray, axis=1)


@pytest.mark.parametrize("liquid", ["milk", "water"])
def test_a_stream_is_seen_where_it_fills_the_correlation_window(liquid):
    """The device matches 9x9 px windows: a stream wide enough to fill half of them returns its
    depth (opaque) or scatters the pattern (transparent: invalid); one under a quarter of
    them is lost to what lies behind it; in between the pixels are invalid."""
    thick, thick_bg, d, w_thick, s_ray_z = _stream_frame(liquid, 0.004)
    assert w_thick > 4.5
    if liquid == "milk":
        # The stream's depth: its near side, which a ray at angle t to the (vertical) axis meets
        # up to r / sin(t) before its closest approach to the axis; within a depth step.
        sin_t = np.sin(np.arccos(abs(s_ray_z)))
        assert np.all(thick > 0)
        assert np.all(thick <= d + 0.002) and np.all(thick >= d - 0.004 / sin_t - 0.002)
        assert np.all(thick < thick_bg - 0.02)  # well in front of the floor behind it
    else:
        assert np.all(thick == 0)
    thin, thin_bg, _, w_thin, _ = _stream_frame(liquid, 0.0006)
    assert w_thin < 0.25 * 9
    np.testing.assert_array_equal(thin, thin_bg)  # the floor behind it, as without it
    assert np.all(thin_bg > 0)
    mid, _, _, w_mid, _ = _stream_frame(liquid, 0.0017)
    assert 0.25 * 9 < w_mid < 0.5 * 9
    assert np.all(mid == 0)


def test_stream_pieces_hold_their_volume_as_thick_as_their_flow():
    """Continuity: each piece of a falling stream is a capsule of its own volume whose
    cross-section is its flow over its speed (flow parcels: Q = volume / substep), so a
    faster stream is thinner."""
    from pour_gym.liquid.particles import stream_pieces

    world = _flow_world("water", "blue", 0.0)
    for _ in range(22):
        world.step(1.0)
    liq = world.liquid
    view = liq.view()
    r, half = view.radii(), np.linalg.norm(view.axes(), axis=1)
    assert len(r) > 10
    vol = liq._vol * 1e-6
    speed = np.linalg.norm(liq._v, axis=1)
    free = (r < world.bottle.opening_radius) & (speed > 0.05)
    assert free.sum() > 10
    np.testing.assert_allclose(np.pi * r[free] ** 2 * 2 * half[free], vol[free], rtol=1e-9)
    fast, slow = np.argmax(np.where(free, speed, 0)), np.argmin(np.where(free, speed, 1e9))
    assert r[fast] < r[slow]
    world.close()
    # Particles: a line of particles 2 mm apart, falling at 2 m/s.
    x = np.column_stack([np.zeros(50), np.zeros(50), np.arange(50) * 0.002])
    v = np.tile([0.0, 0.0, -2.0], (50, 1))
    radius, axis = stream_pieces(x, v, 1e-8, 0.011)  # 11 particles within reach
    inner = slice(10, 40)  # the line's ends have half the neighbours
    length = 2 * np.linalg.norm(axis[inner], axis=1)
    np.testing.assert_allclose(np.pi * radius[inner] ** 2 * length, 1e-8, rtol=1e-9)
    np.testing.assert_allclose(length, 0.002, rtol=1e-9)  # their spacing
    lone, lone_axis = stream_pieces(x[:1], v[:1], 1e-8, 0.01)
    assert lone[0] == pytest.approx((3e-8 / (4 * np.pi)) ** (1 / 3)) and not lone_axis.any()


def test_full_frame_at_rest_is_the_whole_device_model():
    """The reset's full frame keeps the noise-free device model of the scene at rest and redoes
    the crop: the same depths as the device model over the whole frame, same noise draws."""
    from pour_gym.sensing import camera as cam
    from pour_gym.sensing.camera import Window

    for liquid, pre in (("water", 30.0), ("milk", 20.0)):
        world = _flow_world(liquid, "text", pre)
        s = RGBDSensor(world.scene, world.liquid_props)
        view = world.liquid.view()
        s.capture(view, np.random.default_rng(0), full=True)  # the render is kept from here
        a = s.capture(view, np.random.default_rng(5), full=True)
        key = next(k for k in cam._RENDERS if k[0] is world.scene.bottle and k[1] is world.cup)
        rgb, z, normal = (x.copy() for x in cam._RENDERS[key])
        full = Window(0, 0, 640, 480)
        rays, de = s._rays_of(full), np.zeros_like(z)
        inv = ~np.isfinite(z)
        s._surface_compiled(view.surface_z, full, rays, z, normal, rgb, de)
        b = s._device(z, rays, normal, de, inv, np.random.default_rng(5))
        assert np.array_equal(a.depth, b.astype(np.float32))
        assert np.array_equal(a.rgb, rgb)
        assert np.mean(a.depth > 0) > 0.8
        world.close()


@pytest.mark.parametrize("cup", ["blue", "text", "patterned"])
def test_wall_hit_is_where_a_fine_bisection_leaves_the_wall(cup):
    """The refracted ray's exit through the cup's wall, solved per cone piece, is the crossing
    a 40-step bisection along the ray finds (to 1e-9 m), for rays that end beyond the floor."""
    from pour_gym.sensing.liquid_kernels import wall_hit

    c = get_cup(cup)
    pz, pr = np.asarray(c.profile_z, float), np.asarray(c.profile_r, float)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(400):
        h = rng.uniform(0.01, 0.08)
        ang, rad = rng.uniform(0, 2 * np.pi), rng.uniform(0, 0.9) * c.inner_radius(h)
        a = np.array([rad * np.cos(ang), rad * np.sin(ang), h])
        t = np.array([*rng.normal(size=2) * 0.4, -1.0])
        s_floor = h / -t[2]
        if np.hypot(*(a[:2] + s_floor * t[:2])) <= c.bottom_radius:
            continue  # meets the floor, not the wall
        lo, hi = 0.0, s_floor
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            q = a + mid * t
            lo, hi = (lo, mid) if np.hypot(q[0], q[1]) > c.inner_radius(q[2]) else (mid, hi)
        assert wall_hit(*a, *t, s_floor, pz, pr) == pytest.approx(hi, abs=1e-9)
        checked += 1
    assert checked > 100


def test_device_model_kept_per_window_is_the_one_redone(monkeypatch):
    """The per-step capture keeps the device model's noise-free part from the window's previous
    frame and redoes the pixels whose inputs changed: over pours of water and milk (the
    bottle, the stream and the surface moving, refraction included), every frame's depth is
    the device model computed afresh, with the same noise draws."""
    import copy

    import gymnasium as gym

    import pour_gym  # noqa: F401

    fresh = RGBDSensor._device
    kept, differ = [], []

    def both(self, z, rays, normal, disp_extra, invalid, rng, w_out=None, win=None):
        twin = copy.deepcopy(rng)
        a = fresh(self, z, rays, normal, disp_extra, invalid, rng, w_out, win)
        b = fresh(self, z, rays, normal, disp_extra, invalid, twin, w_out, None)
        # Recorded, not asserted here: the env reports an error inside a step as its own.
        differ.append(int(np.sum(a != b)))
        kept.append(win is not None)
        return a

    from agents.p_controller import PController

    monkeypatch.setattr(RGBDSensor, "_device", both)
    for liquid in ("water", "milk"):
        env = gym.make("Pour-v1", liquid_model="flow", liquid=liquid, target_height_mm=40.0)
        obs, _ = env.reset(seed=2)
        agent, state, done = PController(), None, False
        while not done:
            action, state = agent.predict(obs, state)
            obs, _, term, trunc, info = env.step(action)
            done = term or trunc
        assert term and abs(info["true_height_mm"] - 40.0) < 5.0  # a whole pour
        env.close()
    assert sum(kept) > 300
    assert not any(differ), f"{sum(d > 0 for d in differ)} frames differ"


def test_bottle_cast_in_its_pixel_box_is_the_whole_windows_cast():
    """The per-step cast tries the bottle only on the pixels of its bounding box's projection
    (``raycast.box_pixels``): over bottle poses all around the cup, in the crop, at its edges,
    out of it and behind the camera, that gives the same depths and body ids as casting every
    pixel."""
    from pour_gym.sensing import raycast
    from pour_gym.sensing.camera import _TINY_SAMPLE
    from pour_gym.sim.world import WorldConfig
    from pour_gym.world.transforms import Pose

    world = PourWorld("water", "small_opening", "blue", WorldConfig(liquid_model="flow"))
    world.reset(400.0, 0.0)
    s = RGBDSensor(world.scene, world.liquid_props)
    cfg, win = s.config, s.crop
    rays = s._rays_of(win, *_TINY_SAMPLE)
    rng = np.random.default_rng(0)
    cup = world.scene.cup_pose.position
    hit = partial = empty = 0
    for k in range(300):
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        rot = q * np.sign(np.diag(r))
        rot[:, 2] *= np.linalg.det(rot)  # a rotation, not a reflection
        # Around the cup, and every tenth pose around the camera (partly behind it).
        centre = cup if k % 10 else s.C
        pose = Pose(centre + rng.uniform(-0.25, 0.25, 3), rot)
        args = (s.C, rays, s._segs[1:], s._nseg[1:], pose.rotation[None], pose.position[None])
        args += (s._bound[1:], 2)
        z0, body0 = np.full((win.height, win.width), np.inf), np.full(rays.shape[:2], -1)
        z_all, body_all, z_box, body_box = z0.copy(), body0.copy(), z0.copy(), body0.copy()
        raycast.cast_bodies(*args, z_all, body_all, (0, win.height), (0, win.width))
        rows, cols = raycast.box_pixels(
            s.C, s.R, cfg.focal_px, cfg.cx, cfg.cy, *_TINY_SAMPLE, pose.rotation,
            pose.position, s._bound[1], (win.u0, win.v0, win.width, win.height),
        )  # fmt: skip
        raycast.cast_bodies(*args, z_box, body_box, rows, cols)
        assert np.array_equal(z_all, z_box) and np.array_equal(body_all, body_box)
        seen = bool((body_all == 2).any())
        size = (rows[1] - rows[0]) * (cols[1] - cols[0])
        hit += seen
        partial += seen and size < win.height * win.width
        empty += size == 0
    world.close()
    assert hit > 40 and partial > 40 and empty > 100


@pytest.mark.parametrize("cup", ["blue", "text", "patterned"])
def test_liquid_is_present_only_where_it_is_told_from_the_noise(cup):
    """The 'liquid present' test (the height over five of its standard errors) takes no frame
    of an empty cup for liquid, and finds 4 mm of water at rest in most frames (the old
    threshold, 1.5 mm of raw height, needed ~5.6 mm of water)."""
    from pour_gym.commands.static import empty_cup_readings
    from pour_gym.sensing.perception import PerceptionConfig

    cfg = PerceptionConfig()
    ms = [m for m in empty_cup_readings("water", cup, 300, seed=3) if m.raw_mm is not None]
    assert len(ms) == 300
    se = cfg.noise_correlation * cfg.static_spread * 1e3
    z = [m.raw_mm / (se / np.sqrt(m.n_points)) for m in ms]
    assert max(z) < cfg.detect_sigmas
    if cup == "blue":
        world = _settled("water", cup, 4.0)
        _, got = _estimate(world, frames=20, seed=4)
        assert sum(m.detected for m in got) >= 15
        world.close()


def test_static_empty_prints_the_noise_the_presence_test_is_set_from():
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "pour_gym.commands.cli", "static", "--empty", "--frames", "30",
           "--liquid", "water", "--cup", "blue"]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    row = next(line for line in r.stdout.splitlines() if line.split()[:2] == ["water", "blue"])
    points, mean, std, scatter, naive, factor, max_se, false = map(float, row.split()[2:])
    assert points > 300 and abs(mean) < 0.2 and 1.2 < scatter < 1.8 and false == 0
    assert max_se < 5.0
