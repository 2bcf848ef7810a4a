"""The surface the camera sees: the particles' own, the flow liquid's crater, the refraction
trace on a surface that is not flat, and a sensor that never reads the score."""

import dataclasses

import numpy as np
import pytest
from scipy import ndimage
from scipy.optimize import minimize

from pour_gym.liquid.base import LiquidModel, LiquidView
from pour_gym.liquid.particles import ParticleLiquid, PBFConfig
from pour_gym.liquid.surface import HeightField
from pour_gym.sensing.camera import CameraConfig, RGBDSensor
from pour_gym.sim.world import PourWorld, WorldConfig
from pour_gym.world.catalog import get_bottle, get_cup, get_liquid
from pour_gym.world.transforms import Pose

ASIDE = Pose(np.array([0.0, 0.3, 0.08]), np.eye(3))
FLOW = WorldConfig(liquid_model="flow")


def _nodes(field: HeightField) -> tuple[np.ndarray, np.ndarray]:
    g = np.arange(field.z.shape[0]) * field.cell
    return np.meshgrid(field.x0 + g, field.y0 + g)


@pytest.mark.parametrize("cup_name", ["blue", "text", "patterned"])
def test_settled_particle_surface_stands_at_the_volume_height(cup_name):
    """Settled fills at three heights: the reconstructed surface is within 0.5 mm of the
    volume function's height on average over the cup, and within 2 mm everywhere in the part
    the pipeline reads (0.6 of the rim's radius)."""
    cup = get_cup(cup_name)
    for height in (20.0, 45.0, 70.0):
        liq = ParticleLiquid(
            get_liquid("water"), get_bottle("small_opening"), cup, Pose.identity(),
            PBFConfig(settle_time=0.0),
        )  # fmt: skip
        liq.reset(ASIDE, 0.0, height)
        liq.advance([ASIDE] * 360, liq.config.substep)
        view = liq.view()
        assert view.surface_z is None and len(view.stream) == 0  # all of it is the body
        f = view.field
        truth = float(cup.height_mm(liq.volumes().cup_ml))
        gx, gy = _nodes(f)
        rho = np.hypot(gx, gy)
        err = (f.z - f.floor_z) * 1e3 - truth
        cupwide = rho < cup.inner_radius(truth * 1e-3) - liq.config.spacing
        assert abs(err[cupwide].mean()) <= 0.5, (height, err[cupwide].mean())
        seen = rho < 0.6 * cup.opening_radius
        assert np.abs(err[seen]).max() <= 2.0, (height, np.abs(err[seen]).max())


def _milk_pour_with_stream():
    """A particle pour of milk into a pre-filled cup, stopped while the stream lands; and its
    sensing, the cup found before the pour."""
    from pour_gym.sensing.height import HeightSensing

    world = PourWorld("milk", "small_opening", "blue")
    world.reset(350.0, 30.0)
    sensing = HeightSensing(world, camera=CameraConfig(noise=False))
    sensing.reset(np.random.default_rng(0))
    while world.volumes().cup_ml < world.cup.volume_ml(30.0) + 60.0 and world.time < 8.0:
        world.step(1.0 if world.wrist_angle < np.radians(100) else 0.0)
    return world, sensing


@pytest.mark.heavy
def test_a_stream_landing_in_milk_digs_the_surface_and_moves_the_measurement():
    world, sensing = _milk_pour_with_stream()
    view = world.liquid.view()
    f = view.field
    assert f is not None and len(view.stream) > 10
    cup = world.scene.cup_pose.position
    # The impact: where the five lowest drops falling inside the cup are.
    inside = view.stream[np.hypot(*(view.stream[:, :2] - cup[:2]).T) < world.cup.bottom_radius]
    impact = inside[np.argsort(inside[:, 2])[:5], :2].mean(0)
    gx, gy = _nodes(f)
    d = np.hypot(gx - impact[0], gy - impact[1])
    wet = f.wet() & (np.hypot(gx - cup[0], gy - cup[1]) < world.cup.bottom_radius - 0.003)
    under = f.z[(d < 0.008) & wet].mean()
    away = f.z[(d > 0.03) & wet].mean()
    assert under < away - 0.001, (under, away)
    # The measurement differs from what the flat disc at the true height would give.
    est, win = sensing.estimator, sensing._window
    ours = est.measure(sensing.sensor.capture(view, np.random.default_rng(1), window=win))
    true_z = cup[2] + world.cup.floor_z + world.liquid.true_cup_height_mm() * 1e-3
    flat = LiquidView(true_z, view.stream, view.particle_radius)
    disc = est.measure(sensing.sensor.capture(flat, np.random.default_rng(1), window=win))
    assert ours.raw_mm is not None and disc.raw_mm is not None
    assert abs(ours.raw_mm - disc.raw_mm) > 0.2, (ours.raw_mm, disc.raw_mm)
    world.close()


def _sensor(liquid: str, pre_mm: float = 30.0):
    world = PourWorld(liquid, "small_opening", "blue", FLOW)
    world.reset(400.0, pre_mm)
    return world, RGBDSensor(world.scene, world.liquid_props, CameraConfig(noise=False))


def _field_frame(s: RGBDSensor, field: HeightField):
    win = s.crop
    rays = s._rays_of(win)
    rgb, z, normal = s._cast(win, s._rays_of(win, -0.5, 0.5), rays)
    disp, invalid = np.zeros_like(z), ~np.isfinite(z)
    s._draw_field(field, win, rays, z, normal, rgb, disp, invalid)
    return rgb, z, normal, disp, invalid


def _trace_frame(s: RGBDSensor, field: HeightField):
    """:func:`_field_frame` with each pixel's own view only (no window matching); the opaque
    surface's depth in place of the disparity."""
    win = s.crop
    rays = s._rays_of(win)
    rgb, z, normal = s._cast(win, s._rays_of(win, -0.5, 0.5), rays)
    z0 = z.copy()
    disp, invalid = np.zeros_like(z), ~np.isfinite(z)
    s._trace_field(field, win, rays, z, normal, rgb, disp, invalid)
    if not s.liquid.transparent:
        disp = np.where(z != z0, z, np.nan)
    return rgb, z, normal, disp, invalid


def _plane(world, slope_x: float, slope_y: float, height_mm: float) -> HeightField:
    cp = world.scene.cup_pose.position
    floor = cp[2] + world.cup.floor_z
    cell, n = 0.0025, 41
    x0, y0 = cp[0] - 0.05, cp[1] - 0.05
    g = np.arange(n) * cell
    gx, gy = np.meshgrid(x0 + g, y0 + g)
    z = floor + height_mm * 1e-3 + slope_x * (gx - cp[0]) + slope_y * (gy - cp[1])
    return HeightField(x0, y0, cell, z, floor)


@pytest.mark.parametrize("liquid", ["water", "milk"])
def test_a_flat_field_gives_the_flat_surfaces_frames(liquid):
    world, s = _sensor(liquid)
    zs = world.liquid.view().surface_z
    field = _plane(
        world, 0.0, 0.0, (zs - world.scene.cup_pose.position[2] - world.cup.floor_z) * 1e3
    )
    win = s.crop
    rays = s._rays_of(win)
    base = s._cast(win, s._rays_of(win, -0.5, 0.5), rays)
    rgb, z, normal = (a.copy() for a in base)
    disp = np.zeros_like(z)
    s._surface_compiled(zs, win, rays, z, normal, rgb, disp)
    rgb2, z2, normal2, own, invalid2 = _trace_frame(s, field)
    on = (disp > 0) if liquid == "water" else (z != base[1])
    assert on.sum() > 500
    assert not invalid2[on].any()
    np.testing.assert_allclose(z2, z, rtol=0, atol=1e-9)
    np.testing.assert_allclose(normal2, normal, rtol=0, atol=1e-9)
    if liquid == "water":
        np.testing.assert_allclose(own, disp, rtol=0, atol=1e-6)  # each pixel's own trace
    assert np.abs(rgb2.astype(int) - rgb.astype(int)).max() <= 1
    # Matched over the window: the pixel's own disparity wherever the window sees a smooth
    # part of the refracted image (5 px from the surface's edge and from the rays that reach
    # the wall, where the refracted image jumps); valid there, and all but a few pixels at the
    # jumps valid.
    *_, matched, invalid3 = _field_frame(s, field)
    assert invalid3[on].sum() <= 0.01 * on.sum()
    if liquid == "water":
        jumps = ~on | (np.abs(normal[..., 2]) < 0.5)
        smooth = on & ~ndimage.binary_dilation(jumps, iterations=5)
        assert smooth.sum() > 300 and not invalid3[smooth].any()
        np.testing.assert_allclose(matched[smooth], disp[smooth], rtol=0, atol=0.01)
    else:
        fb = s.config.focal_px * s.config.baseline
        np.testing.assert_allclose(matched[on], fb / z[on], rtol=0, atol=1e-9)
    world.close()


def test_refraction_on_a_tilted_plane_is_snells_law_in_closed_form():
    """Water under a plane tilted ~5 deg: each traced disparity is the one found from Snell's
    law at the plane (the refracted ray to the floor) and the projector's path to that point
    minimised over the plane (Fermat, a 2-D minimisation, not the kernel's 1-D solve)."""
    world, s = _sensor("water")
    n_l = world.liquid_props.refractive_index
    field = _plane(world, 0.06, -0.05, 35.0)
    _, _, _, disp, invalid = _field_frame(s, field)
    cp = world.scene.cup_pose.position
    floor = cp[2] + world.cup.floor_z
    nrm = np.array([-0.06, 0.05, 1.0]) / np.linalg.norm([-0.06, 0.05, 1.0])
    win = s.crop
    rays = s._rays_of(win)
    z_plane = field.z[20, 20]  # at the cup's axis
    rng = np.random.default_rng(0)
    checked = 0
    for i, j in zip(*np.nonzero(disp > 0), strict=True):
        if rng.random() > 0.05:
            continue
        d = rays[i, j] / np.linalg.norm(rays[i, j])
        # The camera ray meets the plane n . (X - A) = 0, A on the axis at z_plane.
        A = np.array([cp[0], cp[1], z_plane])
        S = s.C + (nrm @ (A - s.C)) / (nrm @ d) * d
        # Snell: the refracted ray keeps the plane of incidence, sin(t) = sin(i) / n.
        cos_i = -d @ nrm
        tang = d + cos_i * nrm
        sin_t = np.sqrt(1 - cos_i**2) / n_l
        t_dir = sin_t * tang / np.linalg.norm(tang) - np.sqrt(1 - sin_t**2) * nrm
        P = S + (floor - S[2]) / t_dir[2] * t_dir
        if np.hypot(P[0] - cp[0], P[1] - cp[1]) > world.cup.bottom_radius - 0.003:
            continue
        # Fermat: the projector's light reaches P through the plane point minimising the
        # optical path. Plane coordinates: two axes orthogonal to its normal.
        e1 = np.cross(nrm, [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(nrm, e1)

        def path(q, e1=e1, e2=e2, S=S, P=P):
            Q = S + q[0] * e1 + q[1] * e2
            return np.linalg.norm(Q - s.projector) + n_l * np.linalg.norm(P - Q)

        q = minimize(path, [0.0, 0.0], method="Nelder-Mead",
                     options={"xatol": 1e-11, "fatol": 1e-14, "maxiter": 4000}).x  # fmt: skip
        Q = S + q[0] * e1 + q[1] * e2
        dp = Q - s.projector
        xc = (d @ s.R[:, 0]) / (d @ s.R[:, 2])
        xp = (dp @ s.R[:, 0]) / (dp @ s.R[:, 2])
        expected = s.config.focal_px * (xc - xp)
        assert disp[i, j] == pytest.approx(expected, abs=2e-3), (i, j)
        assert not invalid[i, j]
        checked += 1
    assert checked > 20
    world.close()


@pytest.mark.parametrize("liquid", ["milk", "water"])
def test_a_rippled_surface_is_matched_over_the_window_and_lost_where_it_lenses(liquid):
    """The disparity of a pixel on a surface that is not flat is its correlation window's mean
    (a gentle slope: the pixel's own to within a few hundredths of a pixel, valid), and a pit
    in water, which lenses the pattern so that the window's sub-ray disparities spread by more
    than a pixel, leaves the pixels around it invalid; in milk the same pit still matches."""
    world, s = _sensor(liquid)
    slope = _plane(world, 0.02, 0.0, 35.0)
    *_, disp, invalid = _field_frame(s, slope)
    _, _, normal, own, own_invalid = _trace_frame(s, slope)
    on = own > 0 if liquid == "water" else np.isfinite(own)
    # Away from where the refracted image jumps (the surface's edge, the rays to the wall).
    jumps = ~on | own_invalid | (np.abs(normal[..., 2]) < 0.5)
    smooth = on & ~ndimage.binary_dilation(jumps, iterations=5)
    assert smooth.sum() > 500 and not invalid[smooth].any()
    assert invalid[on].sum() <= 0.01 * on.sum()
    if liquid == "water":
        # The pixel's own disparity, well under the device's 1/8 px step.
        assert np.abs(disp[smooth] - own[smooth]).max() < 0.05
    z = slope.z.copy()
    z[19:22, 19:22] -= 0.006  # a 6 mm pit 7.5 mm wide at the axis
    *_, invalid_pit = _field_frame(s, dataclasses.replace(slope, z=z))
    if liquid == "water":
        assert invalid_pit.sum() > invalid.sum() + 10  # the pit lenses the pattern
    else:
        # An opaque pit shifts the pattern by under half a pixel: it still matches (all but a
        # few pixels on its rim, where the slope turns within the window).
        assert invalid_pit.sum() <= invalid.sum() + 4
    world.close()


def test_flow_surface_is_flat_at_rest_and_dug_under_the_stream():
    world = PourWorld("milk", "small_opening", "blue", FLOW)
    world.reset(400.0, 20.0)
    assert world.liquid.view().field is None  # at rest: flat
    assert world.liquid.config.crater.gain > 0  # the fitted crater
    while world.volumes().cup_ml < world.cup.volume_ml(20.0) + 40.0 and world.time < 8.0:
        world.step(1.0 if world.wrist_angle < np.radians(100) else 0.0)
    view = world.liquid.view()
    f = view.field
    assert f is not None
    xy = world.liquid.crater.xy
    assert f.at(xy[0], xy[1]) < view.stream[:, 2].min()  # the stream reaches into it
    cp = world.scene.cup_pose.position
    level = cp[2] + world.cup.floor_z + world.liquid.cup_surface_mm() * 1e-3
    assert f.at(xy[0], xy[1]) < level - 0.0005
    while world.wrist_angle > 0.0 or world.liquid.view().field is not None:
        world.step(-1.0)
        assert world.time < 30.0
    world.close()


def _perturbed_scoring(monkeypatch):
    """The ruler's height (the scored quantity) made 7 mm wrong: the cup's volume through its
    height function, as ``true_cup_height_mm`` reads it."""
    real_h = LiquidModel._cup_height_mm
    monkeypatch.setattr(LiquidModel, "_cup_height_mm", lambda self, ml: real_h(self, ml) + 7.0)


@pytest.mark.parametrize("liquid_model", ["flow", "particles"])
def test_the_sensor_does_not_read_the_score(monkeypatch, liquid_model):
    """A pour sensed with the scoring path perturbed gives the same frames and heights."""
    import gymnasium as gym

    import pour_gym  # noqa: F401

    steps = 120 if liquid_model == "flow" else 40

    def sensed(perturb: bool):
        with monkeypatch.context() as m:
            if perturb:
                _perturbed_scoring(m)
            env = gym.make("Pour-v1", liquid="milk", liquid_model=liquid_model)
            obs, info = env.reset(seed=4)
            out, true = [obs], [info["true_height_mm"]]
            for _ in range(steps):
                obs, _, term, trunc, info = env.step(np.array([0.5]))
                out.append(obs)
                true.append(info["true_height_mm"])
                if term or trunc:
                    break
            depth = env.unwrapped.sensing.last_frame.depth.copy()
            env.close()
        return np.array(out), np.array(true), depth

    obs_a, true_a, depth_a = sensed(False)
    obs_b, true_b, depth_b = sensed(True)
    assert np.max(true_a) > 5.0  # liquid reached the cup
    assert np.allclose(true_b, true_a + 7.0)  # the perturbation reached the score
    # Every entry, the sensed ones (height, rate, remaining, validity, age) among them.
    assert obs_a.shape == obs_b.shape and obs_a.shape[1] == 9
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(depth_a, depth_b)


def test_sensor_error_command_writes_its_table(tmp_path):
    """``pour-gym sensor-error`` on the flow liquid: every step in errors.csv, the landing
    and settled phases of both optical classes in summary.md; a bad model exits 2."""
    import csv
    import subprocess
    import sys

    from pour_gym.commands.cli import main

    assert (
        main(["sensor-error", "--liquid-model", "flow", "--no-figure", "--out", str(tmp_path)]) == 0
    )
    rows = list(csv.DictReader(open(tmp_path / "errors.csv")))
    phases = {(r["class"], r["phase"]) for r in rows}
    for cls in ("transparent", "opaque"):
        assert {(cls, "landing"), (cls, "settled")} <= phases
    assert len(rows) > 300 and all(r["model"] == "flow" for r in rows)
    summary = (tmp_path / "summary.md").read_text()
    # Both classes in the blue cup, water in the text and patterned cups too; the first
    # height of each pour.
    assert summary.count("| flow |") == 8 + 6
    assert {r["cup"] for r in rows if r["liquid"] == "water"} == {"blue", "text", "patterned"}
    landing = [float(r["error_mm"]) for r in rows if r["phase"] == "landing" and r["error_mm"]]
    assert len(landing) > 50 and np.std(landing) > 0.1  # the stream disturbs the reading
    bad = subprocess.run(
        [sys.executable, "-m", "pour_gym.commands.cli", "sensor-error", "--liquid-model", "sph"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "invalid choice: 'sph'" in bad.stderr


@pytest.mark.heavy
def test_the_flow_liquids_crater_holds_on_held_out_pours():
    """On the two held-out pours of ``pour_gym.commands.fit_flow.HELD_OUT`` the fitted surface
    is within twice the largest RMS of the fitted pours (``surface_rms_mm`` in flow.yml) of the
    particles' surface; over the two, it is closer to the particles' surface than a flat one
    is, and on each within 0.02 mm of the flat one's (the crater explains little of the
    particles' surface: on the water pour 1.718 against 1.713 mm, on the olive oil pour 0.891
    against 0.930; see docs/liquid.md)."""
    from dataclasses import replace
    from importlib import resources

    import yaml

    from pour_gym.commands.fit_flow import HELD_OUT, record, surface_rms
    from pour_gym.liquid.flow import FlowConfig
    from pour_gym.liquid.surface import CraterConfig

    fitted = FlowConfig.fitted()
    data = yaml.safe_load(resources.files("pour_gym.data").joinpath("flow.yml").read_text())
    bound = 2.0 * max(data["surface_rms_mm"].values())
    assert fitted.crater.gain > 0.0  # a crater was fitted
    rms = []
    for pour in HELD_OUT:
        rec = record(*pour)
        assert sum(f is not None for f in rec["fields"]) > 20
        ours = surface_rms(rec, fitted)
        flat = surface_rms(rec, replace(fitted, crater=CraterConfig()))
        print(pour, f"fitted {ours:.3f} mm, flat {flat:.3f} mm, bound {bound:.3f} mm")
        assert 0.0 < ours <= bound, (pour, ours, bound)
        assert ours <= flat + 0.02, (pour, ours, flat)
        rms.append((ours, flat))
    ours, flat = np.mean(rms, axis=0)
    assert ours < flat, rms
