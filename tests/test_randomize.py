"""Randomised physics and perception (``Pour-v1(randomize=...)``, ``evaluate --randomize``)."""

import csv
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pour_gym  # noqa: F401
from pour_gym import randomize as rnd
from pour_gym.commands.cli import main as cli_main
from pour_gym.commands.evaluate import PourSpec, run_grid, run_pour
from pour_gym.sensing.camera import CameraConfig, DeviceError
from pour_gym.sensing.height import HeightSensing
from pour_gym.sim.world import PourWorld, WorldConfig

ROOT = Path(__file__).resolve().parents[1]
TASK = dict(
    liquid="water",
    bottle="small_opening",
    cup="blue",
    initial_volume_ml=350.0,
    target_height_mm=40.0,
    initial_cup_height_mm=20.0,
    liquid_model="flow",
)
#: An open-loop pour: tilt, hold, back (the same wrist motion whatever the env observes).
SCRIPT = [0.8] * 25 + [0.0] * 20 + [-1.0] * 15


def _scripted(seed=3, steps=None, **kw):
    env = gym.make("Pour-v1", **TASK, **kw)
    obs, info = env.reset(seed=seed)
    out = [(obs, info)]
    for a in SCRIPT[: len(SCRIPT) if steps is None else steps]:
        obs, _, term, trunc, info = env.step(np.array([a], np.float32))
        out.append((obs, info))
        if term or trunc:
            break
    env.close()
    return out


def _fixed(**values):
    return {"randomize": {k: [v, v] for k, v in values.items()}}


def test_the_same_seed_draws_the_same_physics_and_the_same_episode():
    a = _scripted(seed=5, steps=30, randomize=True)
    b = _scripted(seed=5, steps=30, randomize=True)
    assert a[0][1]["physics"] == b[0][1]["physics"]
    for (oa, ia), (ob, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa, ob)
        assert ia["cup_ml"] == ib["cup_ml"]
    c = _scripted(seed=6, steps=1, randomize=True)
    assert all(c[0][1]["physics"][k] != a[0][1]["physics"][k] for k in c[0][1]["physics"])


def test_every_draw_lies_in_its_range_and_covers_every_parameter_of_the_model():
    env = gym.make("Pour-v1", liquid_model="flow", randomize=True)
    ranges = rnd.parse(True, "flow")
    assert "wall_shear_scale" not in ranges and "discharge_scale" in ranges  # the flow model's
    for seed in range(8):
        _, info = env.reset(seed=seed)
        ph = info["physics"]
        assert list(ph) == list(ranges)
        for k, (lo, hi) in ranges.items():
            assert lo <= ph[k] <= hi, (k, ph[k])
    env.close()
    assert "wall_shear_scale" in rnd.parse(True, "particles")
    assert "discharge_scale" not in rnd.parse(True, "particles")


def test_a_heldout_set_is_wider_than_the_default_on_every_parameter():
    for model in ("flow", "particles"):
        held, default = rnd.load_ranges("heldout", model), rnd.parse(True, model)
        assert list(held) == list(default)
        for k, (lo, hi) in default.items():
            assert held[k][0] <= lo and held[k][1] >= hi and held[k] != (lo, hi), k


def test_no_randomisation_is_the_committed_env_pour_for_pour():
    """``randomize=False`` (the default): two pours of the committed flow grid reproduce."""
    with open(ROOT / "docs/results/flow_p-controller/pours.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in (rows[0], rows[150]):
        spec = PourSpec(
            r["experiment"],
            r["condition"],
            r["liquid"],
            r["bottle"],
            r["cup"],
            float(r["initial_volume_ml"]),
            float(r["target_height_mm"]),
            float(r["initial_cup_height_mm"]),
            int(r["seed"]),
        )
        row = run_pour(spec, "p-controller", "flow", {"randomize": False})
        assert row["final_true_height_mm"] == float(r["final_true_height_mm"])
        assert row["steps"] == int(r["steps"])
        assert not any(k.startswith("physics_") for k in row)


def test_a_higher_discharge_fills_the_cup_faster_on_a_scripted_pour():
    lo = _scripted(**_fixed(discharge_scale=0.8))
    hi = _scripted(**_fixed(discharge_scale=1.2))
    poured = [next(i["cup_ml"] for _, i in run if i["cup_ml"] > 0) for run in (lo, hi)]
    at_hold = [run[30][1]["cup_ml"] for run in (lo, hi)]
    assert at_hold[1] > 1.1 * at_hold[0] > 0, at_hold
    assert poured[0] > 0 and poured[1] > 0


def _sensing(camera=None, error=None, liquid="milk"):
    world = PourWorld(liquid, "small_opening", "blue", WorldConfig(liquid_model="flow"))
    world.reset(300.0, 40.0)
    s = HeightSensing(world, camera=camera or CameraConfig(noise=False))
    s.sensor.cast_full_frames = True
    if error is not None:
        s.sensor.error = error
    reading = s.reset(np.random.default_rng(0))
    return s, reading


def test_a_camera_tilt_moves_the_detected_table_plane():
    s0, _ = _sensing()
    tilted = rnd.vary_camera(CameraConfig(noise=False), 3.0, 0.0, (0.0, 0.0, 0.0))
    s1, r1 = _sensing(camera=tilted)
    n0, n1 = s0.estimator.cup.normal, s1.estimator.cup.normal
    angle = np.degrees(np.arccos(np.clip(n0 @ n1, -1, 1)))
    assert angle == pytest.approx(3.0, abs=0.3)  # the table as the turned camera sees it
    assert r1.measured_mm == pytest.approx(40.0, abs=1.5)  # heights stay on the table's plane


def test_a_depth_bias_moves_the_table_plane_and_a_scale_error_the_measured_height():
    s0, r0 = _sensing()
    s1, r1 = _sensing(error=DeviceError(depth_bias=0.005))
    # The table plane n.p = offset (camera frame, n toward the camera) moves back by the bias
    # along each ray: by 5 mm times the rays' component along the normal.
    shift = (s0.estimator.cup.offset - s1.estimator.cup.offset) * 1e3
    assert shift == pytest.approx(5.0 * abs(s0.estimator.cup.normal[2]), rel=0.15)
    assert r1.measured_mm == pytest.approx(r0.measured_mm, abs=0.5)  # referenced to the table
    s2, r2 = _sensing(error=DeviceError(depth_scale=1.03))
    rise = r2.measured_mm - r0.measured_mm
    # Every camera-frame point scales by 1.03, so does its height above the table plane:
    # +3 % of the height above the table (the 40 mm fill stands on the cup's 6 mm floor).
    assert rise == pytest.approx(0.03 * (r0.measured_mm + 6.0), rel=0.3)


def test_a_longer_sensing_latency_delays_the_observation_by_its_steps():
    short = _scripted(**_fixed(sensing_latency_s=0.6))
    long = _scripted(**_fixed(sensing_latency_s=1.0))
    h_short = np.array([o[0] for o, _ in short])
    h_long = np.array([o[0] for o, _ in long])
    assert np.any(h_short > 5.0)
    np.testing.assert_array_equal(h_long[4:], h_short[:-4])  # 0.4 s = 4 control steps


def test_latency_jitter_makes_some_readings_late():
    base = _scripted(**_fixed(latency_jitter=0.0))
    jit = _scripted(**_fixed(latency_jitter=0.5))
    age_b = np.array([o[7] for o, _ in base])
    age_j = np.array([o[7] for o, _ in jit])
    late = np.isclose(age_j - age_b, 0.1)
    assert 0.2 < late.mean() < 0.8  # about half the steps a frame late
    assert np.all(np.isclose(age_j - age_b, 0.0) | late)


@pytest.mark.parametrize("name", [p.name for p in rnd.PARAMS if "flow" in p.models])
def test_every_parameter_changes_the_episode(name):
    lo, hi = rnd.PARAM[name].default
    a = _scripted(steps=40, **_fixed(**{name: lo}))
    b = _scripted(steps=40, **_fixed(**{name: hi}))
    assert a[0][1]["physics"] == {name: lo}
    differs = any(
        not np.array_equal(oa, ob) or ia["cup_ml"] != ib["cup_ml"]
        for (oa, ia), (ob, ib) in zip(a, b, strict=False)
    )
    assert differs, f"{name} at {lo} and {hi} gave the same episode"


def _cup_ml(ep):
    return ep[-1][1]["cup_ml"]


def _mean_angle(ep):
    return float(np.mean([o[4] for o, _ in ep]))


def _mean_age(ep):
    return float(np.mean([o[7] for o, _ in ep if o[6] > 0.5]))


#: The parameters whose direction physics gives, on the scripted pour: (what the episode shows,
#: +1 if it grows with the parameter, -1 if it falls, why).
DIRECTIONS = {
    "discharge_scale": (_cup_ml, +1, "a freer opening passes more liquid"),
    "viscosity_scale": (_cup_ml, -1, "a more viscous liquid flows slower"),
    "bottle_volume_scale": (_cup_ml, +1, "more liquid in the bottle: a higher head"),
    "sensing_latency_s": (_mean_age, +1, "a later frame is an older measurement"),
    "latency_jitter": (_mean_age, +1, "more frames a step late"),
    "actuation_latency_s": (_mean_angle, -1, "the wrist follows its commands later"),
    "max_accel": (_mean_angle, +1, "the wrist reaches the commanded speed sooner"),
    "depth_scale": (lambda ep: float(ep[-1][0][0]), +1, "a longer depth raises the height"),
    "frame_dropout": (lambda ep: sum(o[6] > 0.5 for o, _ in ep), -1, "fewer frames arrive"),
    "cup_depth_scale": (
        lambda ep: ep[-1][1]["true_height_mm"] / ep[-1][1]["cup_ml"],
        +1,
        "a cup stretched upward holds less per mm",
    ),
    "cup_flare_scale": (
        lambda ep: ep[-1][1]["true_height_mm"] / ep[-1][1]["cup_ml"],
        -1,
        "a cup widening faster holds more per mm",
    ),
}


@pytest.mark.parametrize("name", sorted(DIRECTIONS))
def test_each_parameter_moves_the_episode_the_way_physics_says(name):
    """Low and high ends of the default range: the measure moves in the parameter's physical
    direction (a parameter applied with the wrong sign fails)."""
    measure, sign, why = DIRECTIONS[name]
    lo, hi = rnd.PARAM[name].default
    a = measure(_scripted(steps=40, **_fixed(**{name: lo})))
    b = measure(_scripted(steps=40, **_fixed(**{name: hi})))
    assert sign * (b - a) > 0, f"{name} {lo} -> {hi}: {a} -> {b}, but {why}"


def test_the_cup_draw_keeps_the_floor_and_scales_depth_and_flare():
    from pour_gym.world.catalog import get_cup

    cup = get_cup("patterned")
    v = rnd.vary_cup(cup, 1.1, 0.5)
    assert v.profile_r[0] == cup.profile_r[0] and v.name == cup.name
    assert v.profile_z[-1] == pytest.approx(1.1 * cup.profile_z[-1])
    assert v.profile_r[-1] - v.profile_r[0] == pytest.approx(
        0.5 * (cup.profile_r[-1] - cup.profile_r[0])
    )
    assert rnd.vary_cup(cup, 1.0, 1.0) is cup


@pytest.mark.parametrize(
    "spec, words",
    [
        ({"gravity": [1, 2]}, "unknown 'gravity'; valid for liquid_model='flow': discharge_scale"),
        ({"wall_shear_scale": [1, 1.2]}, "not a parameter of the flow liquid"),
        ({"discharge_scale": [1.2, 1.0]}, "low <= high"),
        ({"discharge_scale": [0.1, 1.0]}, "outside what the physics allows, [0.5, 1.5]"),
        ({"discharge_scale": 1.0}, "must be [low, high]"),
        ("yes", "must be False, True or a mapping"),
    ],
)
def test_bad_randomize_input_is_one_clear_error(spec, words):
    with pytest.raises(ValueError, match=None) as err:
        gym.make("Pour-v1", liquid_model="flow", randomize=spec)
    assert words in str(err.value)
    assert "\n" not in str(err.value)


def test_evaluate_with_a_bad_randomize_set_exits_with_code_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as ex:
        cli_main(["evaluate", "--randomize", "nosuch", "--out", str(tmp_path / "o")])
    assert ex.value.code == 2
    assert "default, heldout" in capsys.readouterr().err


def test_randomized_evaluation_gives_every_agent_the_same_draws_and_resumes(tmp_path):
    specs = [
        PourSpec("initial_volume", "300", "milk", "small_opening", "text", 300.0, 40.0, 0.0, 11),
        PourSpec("initial_volume", "400", "water", "wide_opening", "blue", 400.0, 50.0, 0.0, 12),
    ]
    ranges = rnd.load_ranges("heldout", "flow")
    info = {"agent": "p-controller", "liquid_model": "flow", "randomize": ranges}
    info = {**info, "randomize": {k: list(v) for k, v in ranges.items()}}
    part = tmp_path / "a" / "pours.partial.csv"
    a = run_grid(specs[:1], "p-controller", 1, part, "flow", info)
    a = run_grid(specs, "p-controller", 1, part, "flow", info)  # resumed: the first pour kept
    lead = {**info, "agent": "p-controller-lead"}
    b = run_grid(specs, "p-controller-lead", 1, tmp_path / "b" / "pours.partial.csv", "flow", lead)
    cols = [c for c in a[0] if c.startswith("physics_")]
    assert len(cols) == len(ranges)
    for ra, rb in zip(a, b, strict=True):
        assert [ra[c] for c in cols] == [rb[c] for c in cols]
    assert a[0]["physics_discharge_scale"] != a[1]["physics_discharge_scale"]
    with open(part, newline="") as fh:
        header = next(csv.reader(fh))
    assert header[-len(cols) :] == cols
    with pytest.raises(ValueError, match="randomize"):
        run_grid(specs, "p-controller", 1, part, "flow", {**info, "randomize": None})


def test_a_randomised_env_passes_the_env_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("Pour-v1", liquid_model="flow", randomize=True)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    env.close()


def test_the_particle_liquid_takes_its_own_parameters():
    """The particles' viscosity and wall shear reach the solver's coefficients."""
    kw = dict(TASK, liquid_model="particles")
    envs = {}
    for k in (1.0, 2.0):
        env = gym.make("Pour-v1", **kw, **_fixed(viscosity_scale=k, wall_shear_scale=k))
        _, info = env.reset(seed=1)
        assert info["physics"] == {"viscosity_scale": k, "wall_shear_scale": k}
        env.step(np.array([0.5], np.float32))
        envs[k] = env.unwrapped.world.liquid
        env.close()
    assert envs[2.0]._visc > envs[1.0]._visc and envs[2.0]._wall_visc > envs[1.0]._wall_visc
