"""The env's options for learners: the action history, the time left, the state rung and the
tilted start (each off by default, the default episodes unchanged)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pour_gym  # noqa: F401  (registers Pour-v1)
from pour_gym.env import OBS_INDEX, obs_spec

TASK = dict(liquid="water", bottle="small_opening", cup="blue", initial_volume_ml=400.0,
            target_height_mm=40.0, liquid_model="flow")  # fmt: skip
ACTIONS = (0.3, -0.2, 1.0, 1.0, 0.5, 0.0, -1.0)


def _make(**kw):
    return gym.make("Pour-v1", **{**TASK, **kw})


def test_action_history_holds_the_actions_given_oldest_first():
    env = _make(obs_action_history=3)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (12,) and env.observation_space.shape == (12,)
    assert np.all(obs[9:] == 0.0)  # nothing given yet
    given = []
    for a in ACTIONS:
        obs, *_ = env.step(np.array([a], np.float32))
        given.append(a)
        want = [0.0, 0.0, 0.0, *given][-3:]
        np.testing.assert_array_equal(obs[9:], np.float32(want))
    assert [e[0] for e in obs_spec(obs_action_history=3)[9:]] == [
        "action_t-3", "action_t-2", "action_t-1"
    ]  # fmt: skip
    env.close()


def test_time_left_falls_by_one_control_period_each_step_from_the_time_limit():
    env = _make(obs_time_left=True, control_hz=10.0)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (10,) and obs[-1] == pytest.approx(60.0)  # 600 steps at 10 Hz
    for k in range(1, 6):
        obs, *_ = env.step(np.array([0.5], np.float32))
        assert obs[-1] == pytest.approx(60.0 - 0.1 * k, abs=1e-5)
    env.close()
    short = gym.make(
        "Pour-v1", **TASK, obs_time_left=True, time_limit_steps=50, max_episode_steps=50
    )
    obs, _ = short.reset(seed=0)
    assert obs[-1] == pytest.approx(5.0)
    short.close()


def test_state_rung_observes_the_true_height_rate_and_liquid_in_flight():
    env = _make(obs_mode="state")
    obs, info = env.reset(seed=0)
    assert obs.shape == (10,) and obs[OBS_INDEX["measurement_valid"]] == 1.0
    last, flew = info["true_height_mm"], 0.0
    for _ in range(40):
        obs, _, term, trunc, info = env.step(np.array([1.0], np.float32))
        assert obs[OBS_INDEX["estimated_height"]] == pytest.approx(info["true_height_mm"], abs=1e-4)
        rate = (info["true_height_mm"] - last) / 0.1
        assert obs[OBS_INDEX["estimated_rate"]] == pytest.approx(rate, abs=1e-3)
        assert obs[9] == pytest.approx(info["in_flight_ml"], abs=1e-3)
        last, flew = info["true_height_mm"], max(flew, info["in_flight_ml"])
    assert flew > 1.0 and last > 1.0  # it poured, and the rung saw it
    env.close()


@pytest.mark.parametrize(
    "kw",
    [
        {"obs_action_history": 4},
        {"obs_time_left": True},
        {"obs_mode": "state"},
        {"obs_mode": "state", "obs_action_history": 2, "obs_time_left": True},
    ],
)
def test_env_checkers_pass_with_each_option(kw):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = _make(**kw)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    env.close()


def test_with_the_options_off_the_episode_is_the_default_envs_to_the_bit():
    a = _make()
    b = _make(obs_action_history=0, obs_time_left=False, obs_mode="camera")
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    np.testing.assert_array_equal(oa, ob)
    for act in ACTIONS * 3:
        ra = a.step(np.array([act], np.float32))
        rb = b.step(np.array([act], np.float32))
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]
    a.close()
    b.close()


def test_a_tilted_start_is_at_rest_at_its_angle_and_bad_starts_are_refused():
    env = _make(obs_action_history=2)
    obs, info = env.reset(seed=0, options={"wrist_angle_rad": 1.0})
    assert obs[OBS_INDEX["wrist_angle"]] == pytest.approx(1.0, abs=2e-3)
    assert abs(obs[OBS_INDEX["wrist_velocity"]]) < 2e-3
    assert info["spilled_ml"] == 0.0 and np.all(obs[9:] == 0.0)
    obs, _ = env.reset(seed=0)  # the next reset is upright again
    assert obs[OBS_INDEX["wrist_angle"]] == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match=r"wrist_angle_rad must be in \[0, 1.2\]"):
        env.reset(seed=0, options={"wrist_angle_rad": 2.0})
    with pytest.raises(ValueError, match="valid: .*wrist_angle_rad"):
        env.reset(seed=0, options={"wrist_angle": 1.0})
    env.close()


def test_bad_options_are_one_clear_error():
    with pytest.raises(ValueError, match="obs_mode must be one of camera, state"):
        _make(obs_mode="truth")
    with pytest.raises(ValueError, match="obs_action_history must be a whole number"):
        _make(obs_action_history=-1)
    with pytest.raises(ValueError, match="obs_action_history must be a whole number"):
        _make(obs_action_history=2.5)


def test_evaluate_never_starts_tilted_and_refuses_the_state_rung_unless_asked(monkeypatch):
    from pour_gym.commands.evaluate.grid import PourSpec
    from pour_gym.commands.evaluate.runner import run_pour
    from pour_gym.env import PourEnv

    seen = []
    reset = PourEnv.reset

    def spy(self, *, seed=None, options=None):
        seen.append(dict(options or {}))
        return reset(self, seed=seed, options=options)

    monkeypatch.setattr(PourEnv, "reset", spy)
    spec = PourSpec("test", "c", "water", "small_opening", "blue", 300.0, 30.0, 0.0, 0)
    row = run_pour(spec, "p-controller", "flow")
    assert seen and all("wrist_angle_rad" not in o for o in seen) and row["steps"] > 10
    with pytest.raises(ValueError, match="state rung by name"):
        run_pour(spec, "p-controller", "flow", {"obs_mode": "state"})
    row = run_pour(spec, "p-controller", "flow", {"obs_mode": "state"}, state_rung=True)
    assert row["abs_error_mm"] < 10.0  # the paper's controller pours on the true state too
