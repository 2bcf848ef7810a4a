"""Pour-v1: API checkers, determinism, vector envs, a scripted pour, bad input."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import pour_gym  # noqa: F401

FIXED = dict(
    liquid="milk",
    bottle="small_opening",
    cup="text",
    initial_volume_ml=200.0,
    target_height_mm=30.0,
)


@pytest.mark.parametrize("kwargs", [{}, FIXED], ids=["default", "fixed"])
def test_checkers_pass_without_warnings(kwargs):
    env = gym.make("Pour-v1", **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    msgs = [str(w.message) for w in caught if "gymnasium" in w.filename or "stable" in w.filename]
    assert not msgs, msgs
    env.close()


def _rollout(seed, n=12, **kwargs):
    env = gym.make("Pour-v1", **{**FIXED, **kwargs})
    obs, info = env.reset(seed=seed)
    out = [obs.tobytes(), repr(sorted(info.items()))]
    for k in range(n):
        obs, r, term, trunc, info = env.step(np.array([1.0 if k < 9 else 0.0], np.float32))
        out += [obs.tobytes(), repr(r), repr(sorted(info.items()))]
    env.close()
    return out


def _pour_rollout(seed):
    """Past the onset: liquid in flight, in the cup, measured."""
    env = gym.make("Pour-v1", liquid_model="flow", **FIXED)
    obs, info = env.reset(seed=seed)
    out = [obs.tobytes()]
    for k in range(50):
        obs, r, term, trunc, info = env.step(np.array([0.6 if k < 30 else -1.0], np.float32))
        out += [obs.tobytes(), repr(r), repr(sorted(info.items()))]
    env.close()
    return out, info


def test_same_seed_same_everything():
    assert _rollout(3) == _rollout(3)
    a, info = _pour_rollout(5)
    assert info["cup_ml"] > 20.0  # it poured, and was measured on the way
    assert a == _pour_rollout(5)[0]
    assert a != _pour_rollout(6)[0]


def _episode(env, seed, steps=60):
    obs, info = env.reset(seed=seed)
    out = [obs.tobytes()]
    for k in range(steps):
        obs, r, term, trunc, info = env.step(np.array([0.7 if k < 35 else -1.0], np.float32))
        out += [obs.tobytes(), repr(r), repr(sorted(info.items()))]
        if term or trunc:
            break
    return out


def test_an_episode_does_not_depend_on_the_episodes_before():
    """The env keeps a world per (liquid, bottle, cup) across resets: a seed's episode is the
    same in a fresh env and after episodes in the same and in other worlds."""
    fresh = gym.make("Pour-v1", liquid_model="flow")
    first = _episode(fresh, 11)
    fresh.close()
    used = gym.make("Pour-v1", liquid_model="flow")
    keys = set()
    for seed in (11, 3, 4, 5, 11, 7):
        out = _episode(used, seed)
        keys.add((used.unwrapped.task.liquid, used.unwrapped.task.cup))
        if seed == 11:
            assert out == first
    assert len(keys) >= 3  # other worlds came between
    used.close()


def test_same_seed_same_everything_across_processes():
    code = (
        "import hashlib, sys; sys.path.insert(0, 'tests');"
        "from test_env import _rollout;"
        "print(hashlib.sha256(repr(_rollout(4)).encode()).hexdigest())"
    )
    here = [
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.split()[-1]
        for _ in range(2)
    ]
    import hashlib

    assert here[0] == here[1] == hashlib.sha256(repr(_rollout(4)).encode()).hexdigest()


def test_different_seeds_different_tasks():
    env = gym.make("Pour-v1")
    tasks = set()
    for seed in range(6):
        _, info = env.reset(seed=seed)
        tasks.add(
            (
                info["liquid"],
                info["bottle"],
                info["cup"],
                info["initial_volume_ml"],
                info["target_height_mm"],
            )
        )
    env.close()
    assert len(tasks) >= 4


def test_drawn_prefill_is_empty_or_in_the_papers_range():
    from pour_gym.task import sample_task

    rng = np.random.default_rng(0)
    pres = [sample_task(rng, {"initial_cup_height_mm": None}) for _ in range(200)]
    filled = [t for t in pres if t.initial_cup_height_mm > 0]
    assert 60 <= len(filled) <= 140  # about half
    assert all(10.0 <= t.initial_cup_height_mm <= 30.0 for t in filled)
    assert all(t.target_height_mm >= t.initial_cup_height_mm + 10.0 for t in filled)
    assert len({t.initial_cup_height_mm for t in filled}) == len(filled)  # continuous
    # The env draws it per reset when told to, and keeps the default empty cup otherwise.
    env = gym.make("Pour-v1", liquid_model="flow", initial_cup_height_mm=None)
    seen = {env.reset(seed=s)[1]["initial_cup_height_mm"] > 0 for s in range(8)}
    assert seen == {True, False}
    env = gym.make("Pour-v1", liquid_model="flow")
    assert all(env.reset(seed=s)[1]["initial_cup_height_mm"] == 0.0 for s in range(3))
    env.close()


def test_mass_constant_and_close_twice():
    env = gym.make("Pour-v1", **FIXED)
    _, info = env.reset(seed=0)
    total = info["bottle_ml"] + info["cup_ml"] + info["in_flight_ml"] + info["spilled_ml"]
    rng = np.random.default_rng(0)
    for _ in range(30):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        s = info["bottle_ml"] + info["cup_ml"] + info["in_flight_ml"] + info["spilled_ml"]
        assert abs(s - total) <= 1e-9
        if term or trunc:
            break
    env.close()
    env.close()


def test_vector_envs_run():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = gym.make_vec(
        "Pour-v1", num_envs=2, vectorization_mode="async", liquid_model="flow", **FIXED
    )
    obs, _ = venv.reset(seed=1)
    assert obs.shape == (2, 9)
    vec = [obs]
    for _ in range(25):
        obs, r, term, trunc, info = venv.step(np.full((2, 1), 0.6, np.float32))
        vec.append(obs)
    assert r.shape == (2,)
    venv.close()
    # Each sub-env is the single env with the seed gymnasium gives it (seed + index).
    for i in range(2):
        env = gym.make("Pour-v1", liquid_model="flow", **FIXED)
        single = [env.reset(seed=1 + i)[0]]
        for _ in range(25):
            single.append(env.step(np.array([0.6], np.float32))[0])
        env.close()
        assert np.array_equal(np.array(single), np.array(vec)[:, i])
    # "module:id" makes each subprocess import pour_gym (which registers Pour-v1).
    sb3 = make_vec_env(
        "pour_gym:Pour-v1", n_envs=2, vec_env_cls=SubprocVecEnv, env_kwargs=FIXED, seed=0
    )
    obs = sb3.reset()
    obs, r, done, infos = sb3.step(np.ones((2, 1), np.float32))
    assert obs.shape == (2, 9) and len(infos) == 2
    sb3.close()


def test_scripted_open_loop_pour_raises_height_and_ends():
    env = gym.make("Pour-v1", **FIXED)
    obs, info = env.reset(seed=0)
    h0 = info["true_height_mm"]
    term = trunc = False
    k = 0
    while not (term or trunc):
        a = 1.0 if k < 17 else (0.0 if k < 30 else -1.0)  # tilt past onset, hold, tilt back
        obs, r, term, trunc, info = env.step(np.array([a], np.float32))
        k += 1
    env.close()
    assert term and not trunc
    assert info["true_height_mm"] > h0 + 10.0
    assert info["wrist_angle_rad"] < np.radians(2)
    assert "is_success" in info and "reward_progress" in info


def test_render_rgb_array_side_and_camera_views():
    from pour_gym.world.catalog import get_cup

    env = gym.make("Pour-v1", render_mode="rgb_array", render_view="camera", **FIXED)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    # The cup's colour where its bottom centre projects (the image centre, the camera's aim).
    cup_rgb = 255 * np.array(get_cup(FIXED["cup"]).color[:3])
    assert np.abs(img[235:245, 315:325].reshape(-1, 3).mean(0) - cup_rgb).max() < 60
    env.close()
    env = gym.make("Pour-v1", render_mode="rgb_array", liquid_model="flow", **FIXED)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (320, 320, 3)
    for _ in range(40):
        env.step(np.array([0.5], np.float32))
    assert np.mean(env.render() != first) > 0.02  # the bottle has moved, liquid is drawn
    env.close()


def test_record_video_wrapper_writes_an_episode(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = gym.make(
        "Pour-v1", render_mode="rgb_array", liquid_model="flow", max_episode_steps=30, **FIXED
    )
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.array([0.5], np.float32))
        done = term or trunc
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_depth_observation():
    env = gym.make("Pour-v1", observe_depth=True, liquid_model="flow", **FIXED)
    obs, _ = env.reset(seed=0)
    assert obs["depth"].shape == (64, 64) and obs["state"].shape == (9,)
    assert env.observation_space.contains(obs)
    for _ in range(3):
        obs, *_ = env.step(np.array([0.0], np.float32))
    u = env.unwrapped
    assert u.sensing.last_frame.window == u.sensing.sensor.crop  # the whole crop, every step
    d = obs["depth"]
    # The crop's corners see the table, 0.75-0.85 m from the camera along its axis; the cup's
    # inside (its floor, 4 mm above the table at the centre) reads nearer than the table around.
    corners = np.concatenate([d[:4, :4].ravel(), d[:4, -4:].ravel(), d[-4:, :4].ravel()])
    corners = corners[corners > 0]
    assert len(corners) > 20 and 0.7 < np.median(corners) < 0.9
    assert np.mean(d > 0) > 0.6
    env.close()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(liquid="honey"), "carbonated_water, milk, olive_oil, orange_juice, water"),
        (dict(bottle="jar"), "small_opening, wide_opening"),
        (dict(cup="mug"), "blue, patterned, text"),
        (dict(cup="blue", target_height_mm=95.0), r"target_height_mm must be in \(0, 80\]"),
        (
            dict(cup="blue", initial_volume_ml=200.0, target_height_mm=60.0),
            "initial_volume_ml must be in",
        ),
        (
            dict(cup="blue", target_height_mm=30.0, initial_cup_height_mm=30.0),
            "initial_cup_height_mm must be in",
        ),
        (dict(render_mode="ansi"), "render_mode"),
    ],
)
def test_bad_constructor_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("Pour-v1", **kwargs)


def test_bad_step_and_reset_input():
    env = gym.make("Pour-v1", **FIXED)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="unknown options key.*valid: liquid"):
        env.reset(options={"colour": "red"})
    env.close()


def _open_loop(seed, steps=60, **kwargs):
    task = {
        "liquid": "milk",
        "bottle": "small_opening",
        "cup": "blue",
        "initial_volume_ml": 400.0,
        "target_height_mm": 50.0,
    }
    env = gym.make("Pour-v1", liquid_model="flow", **task, **kwargs)
    obs, info = env.reset(seed=seed)
    out = [(obs.copy(), info)]
    for k in range(steps):
        obs, _, _, _, info = env.step(np.array([0.6 if k < 35 else -1.0], np.float32))
        out.append((obs.copy(), info))
    env.close()
    return out


def test_latency_zero_is_no_delay_and_delays_shift_the_readings():
    from pour_gym.env import OBS_INDEX

    none = _open_loop(4, sensing_latency_s=0.0, actuation_latency_s=0.0)
    late = _open_loop(4, sensing_latency_s=0.3, actuation_latency_s=0.0)
    lag = 3  # 0.3 s at 10 Hz
    measured = [i["measured_height_mm"] for _, i in none]
    assert sum(m is not None for m in measured) > 10  # the pour was seen
    for k in range(lag, len(late)):
        # The height seen at step k is the one produced at step k - 3 (same physics: the
        # actions are open loop, the noise the same draws).
        assert late[k][1]["measured_height_mm"] == measured[k - lag]
        assert late[k][1]["true_height_mm"] == none[k][1]["true_height_mm"]
        age = late[k][0][OBS_INDEX["measurement_age"]]
        assert age == pytest.approx(none[k - lag][0][OBS_INDEX["measurement_age"]] + 0.3, abs=1e-5)
    # The actuation delay shifts the wrist by its steps.
    act = _open_loop(4, sensing_latency_s=0.0, actuation_latency_s=0.2)
    ang = [o[OBS_INDEX["wrist_angle"]] for o, _ in none]
    ang2 = [o[OBS_INDEX["wrist_angle"]] for o, _ in act]
    assert ang2[2] == 0.0 and ang2[3] > 0.0
    assert np.allclose(ang2[2:40], ang[:38], atol=1e-6)


def _fixed_env(**kw):
    return gym.make("Pour-v1", liquid_model="flow", **{**FIXED, **kw}).unwrapped


def test_reward_terms_success_and_episode_ends():
    # A careful pour (our rate cascade): success, the terminal formula on the final error.
    from agents.p_controller import PController
    from pour_gym.task import FAILURE_REWARD, REWARD_TERMS, TIME_PER_STEP

    env = _fixed_env()
    obs, first = env.reset(seed=0)
    pc, st, done, total, terms = PController.rate_cascade(), None, False, 0.0, []
    while not done:
        a, st = pc.predict(obs, st)
        obs, r, term, trunc, info = env.step(a)
        terms.append(info)
        total += r
        done = term or trunc
        assert r == pytest.approx(sum(info[k] for k in REWARD_TERMS))
        assert info["reward_time"] == TIME_PER_STEP
    err = abs(info["true_height_mm"] - info["target_height_mm"])
    assert term and info["is_success"] == (err <= 5.0)
    assert info["reward_terminal"] == pytest.approx(max(0.0, 10.0 * (1 - err / 10.0)))
    # The precision terms sum to the change of 10 exp(-|error| / 1 mm) over the episode.
    err0 = abs(info["target_height_mm"] - first["true_height_mm"])
    precision = sum(t["reward_precision"] for t in terms)
    assert precision == pytest.approx(10.0 * (np.exp(-err) - np.exp(-err0)), abs=1e-9)
    assert precision > 0.0  # it ended nearer the target than it started
    assert all(t["reward_terminal"] == 0.0 for t in terms[:-1])
    # Pouring everything into a small target overflows the text cup: -10, terminated, failure.
    env = _fixed_env(initial_volume_ml=450.0, target_height_mm=20.0)
    env.reset(seed=0)
    for _ in range(400):  # hold the bottle at 100 deg, over the cup
        angle = env.world.wrist_angle
        a = np.clip(4.0 * (np.radians(100.0) - angle), -1, 1)
        _, r, term, trunc, info = env.step(np.array([a], np.float32))
        if term:
            break
    assert term and not info["is_success"] and info["reward_terminal"] == FAILURE_REWARD == -10.0
    assert info["cup_ml"] >= 0.98 * env.world.cup.capacity_ml
    env.close()


def test_large_spill_ends_and_wrist_limit_and_time_limit():
    from pour_gym.task import FAILURE_REWARD

    # A bottle held far from the cup spills onto the table.
    env = _fixed_env(max_spill_end_ml=10.0)
    env.reset(seed=0)
    env.world.scene.cup_pose = env.world.scene.cup_pose  # the cup stays; the stream misses:
    env.world.liquid.cup_pose = type(env.world.liquid.cup_pose)(
        np.array([0.3, 0.3, 0.0]), np.eye(3)
    )
    env.world.liquid._consts = (
        *env.world.liquid._consts[:8],
        np.array([0.3, 0.3, 0.0]),
        *env.world.liquid._consts[9:],
    )
    for _ in range(300):
        _, r, term, trunc, info = env.step(np.array([1.0], np.float32))
        assert info["wrist_angle_rad"] <= 2.4 + 0.02  # the joint limit
        if term:
            break
    assert term and info["spilled_ml"] > 10.0 and info["reward_terminal"] == FAILURE_REWARD
    env.close()
    # Holding still never ends the pour: the 600-step limit truncates.
    env = gym.make("Pour-v1", liquid_model="flow", **FIXED)
    env.reset(seed=0)
    steps, trunc = 0, False
    while not trunc:
        _, _, term, trunc, _ = env.step(np.array([0.0], np.float32))
        steps += 1
        assert not term
    assert steps == 600
    env.close()


def test_env_arguments_act():
    # control_hz: the step's duration.
    env = _fixed_env(control_hz=20.0)
    env.reset(seed=0)
    assert env.world.control_dt == pytest.approx(0.05, abs=1e-3)
    env.close()
    # max_wrist_speed: the wrist turns half as far in the same steps at half the speed.
    angles = []
    for speed in (1.0, 0.5):
        env = _fixed_env(max_wrist_speed=speed)
        env.reset(seed=0)
        for _ in range(15):
            _, _, _, _, info = env.step(np.array([1.0], np.float32))
        angles.append(info["wrist_angle_rad"])
        env.close()
    assert angles[1] == pytest.approx(0.5 * angles[0], rel=0.1)
    # reset options override the constructor's task for one episode.
    env = _fixed_env()
    over = {"cup": "blue", "target_height_mm": 45.0, "initial_volume_ml": 400.0}
    _, info = env.reset(seed=0, options=over)
    assert info["cup"] == "blue" and info["target_height_mm"] == 45.0
    _, info = env.reset(seed=0)
    assert info["cup"] == FIXED["cup"]
    env.close()
    # sensor_dropout: that share of the frames gives no measurement (the cup is pre-filled, so
    # every frame sees liquid).
    valid = {}
    for drop in (0.0, 0.5):
        env = _fixed_env(sensor_dropout=drop, initial_cup_height_mm=20.0)
        env.reset(seed=0)
        flags = [env.step(np.array([0.0], np.float32))[0][6] for _ in range(120)]
        valid[drop] = float(np.mean(flags[5:]))  # after the loop delay
        env.close()
    assert valid[0.0] > 0.95 and 0.35 < valid[0.5] < 0.65, valid
    # particle_spacing: a finer liquid has more particles.
    fine = gym.make("Pour-v1", particle_spacing=0.004, **FIXED).unwrapped
    coarse = gym.make("Pour-v1", particle_spacing=0.006, **FIXED).unwrapped
    fine.reset(seed=0)
    coarse.reset(seed=0)
    assert fine.world.liquid.n > 2 * coarse.world.liquid.n
    fine.close()
    coarse.close()


def test_a_custom_cup_and_liquid_pour_and_are_seen():
    from pour_gym import Container, Liquid

    mug = Container(
        "mug", profile_z=(0.0, 0.09), profile_r=(0.033, 0.033), color=(0.8, 0.1, 0.1, 1)
    )
    syrup = Liquid("syrup", 1300.0, 0.2, 1.45, False, (0.6, 0.3, 0.1))
    env = gym.make(
        "Pour-v1",
        liquid_model="flow",
        liquid=syrup,
        cup=mug,
        bottle="wide_opening",
        initial_volume_ml=400.0,
        target_height_mm=40.0,
    )
    obs, info = env.reset(seed=0)
    assert info["cup"] == "mug" and info["liquid"] == "syrup"
    for k in range(40):
        obs, _, _, _, info = env.step(np.array([0.7 if k < 25 else -1.0], np.float32))
    assert info["cup_ml"] > 30.0
    # Opaque: the camera sees the surface, so the measurement follows the truth.
    assert info["measured_height_mm"] == pytest.approx(info["true_height_mm"], abs=3.0)
    env.close()


def test_drawn_tasks_are_never_a_pair_of_the_grids_values():
    """The paper's grid is held out from training: on a sample of resets the drawn volume and
    target are never one of the grid's pairs, and they spread over the paper's ranges."""
    from pour_gym.commands.evaluate import expand, load_grid
    from pour_gym.task import is_grid_pair

    grid = {(s.initial_volume_ml, s.target_height_mm) for s in expand(load_grid())}
    env = gym.make("Pour-v1", liquid_model="flow", initial_cup_height_mm=None)
    drawn = []
    for seed in range(40):
        _, info = env.reset(seed=seed)
        drawn.append((info["initial_volume_ml"], info["target_height_mm"]))
    env.close()
    assert not set(drawn) & grid and not any(is_grid_pair(v, t) for v, t in drawn)
    vols, tgts = np.array(drawn).T
    assert vols.min() < 300 and vols.max() > 400 and tgts.min() < 35 and tgts.max() > 55
    assert len(set(drawn)) == len(drawn)  # continuous


def test_a_draw_that_lands_on_a_grid_pair_is_redrawn():
    """Seed 18's first target draw is 40.0 mm: with the volume fixed at 400 ml that is the
    grid's pair (400 ml, 40 mm), which the draw must refuse and redraw."""
    from pour_gym.task import TARGET_RANGE_MM, is_grid_pair, sample_task

    seed = 18
    first = round(float(np.random.default_rng(seed).uniform(*TARGET_RANGE_MM)), 1)
    assert first == 40.0 and is_grid_pair(400.0, first)  # the draw does land on the pair
    fixed = dict(
        liquid="water", bottle="small_opening", cup="blue", initial_volume_ml=400.0,
        initial_cup_height_mm=0.0,
    )  # fmt: skip
    task = sample_task(np.random.default_rng(seed), fixed)
    assert task.initial_volume_ml == 400.0 and task.target_height_mm != 40.0
    assert not is_grid_pair(task.initial_volume_ml, task.target_height_mm)


@pytest.mark.parametrize("randomize", [False, True])
def test_the_state_rung_without_the_camera_steps_as_with_it(randomize):
    """``camera=False`` on the state rung: the same observations, rewards, ends and reward
    terms to the bit (a fixed task; randomised physics drawn alike at reset), no sensing run,
    the camera's heights NaN; anywhere else it is refused."""
    kw = dict(liquid_model="flow", obs_mode="state", obs_action_history=4, obs_time_left=True,
              liquid="water", bottle="small_opening", cup="text", initial_volume_ml=400.0,
              target_height_mm=45.0, randomize=randomize)  # fmt: skip
    on, off = gym.make("Pour-v1", **kw), gym.make("Pour-v1", camera=False, **kw)
    a, b = on.reset(seed=4), off.reset(seed=4)
    np.testing.assert_array_equal(a[0], b[0])
    assert off.unwrapped.sensing is None and np.isnan(b[1]["estimated_height_mm"])
    assert a[1]["physics"] == b[1]["physics"]
    script = [1.0] * 25 + [0.2] * 60 + [-1.0] * 30 + [0.0] * 40
    for act in script:
        a = on.step(np.array([act], np.float32))
        b = off.step(np.array([act], np.float32))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
        assert all(a[4][k] == b[4][k] for k in ("cup_ml", "spilled_ml", "reward_progress"))
        assert b[4]["raw_height_mm"] is None and np.isnan(b[4]["estimated_height_mm"])
        if a[2]:
            break
    assert a[4]["cup_ml"] > 50.0  # it poured
    on.close()
    off.close()
    for bad in ({}, {"obs_mode": "state", "observe_depth": True}):
        with pytest.raises(ValueError, match="camera=False needs obs_mode='state'"):
            gym.make("Pour-v1", liquid_model="flow", camera=False, **bad)
