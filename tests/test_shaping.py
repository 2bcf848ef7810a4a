"""The training devices (agents.training.shaping): the shaping's sum telescopes and the task's
reward is kept apart; tilted starts decay to upright ones; a config names them."""

import gymnasium as gym
import numpy as np
import pytest
import yaml

import pour_gym  # noqa: F401  (registers Pour-v1)
from agents.training.shaping import (
    SearchShaping,
    TiltedStarts,
    devices_of,
    discounted_sum,
)

TASK = dict(liquid="water", bottle="small_opening", cup="blue", initial_volume_ml=300.0,
            target_height_mm=30.0, liquid_model="flow")  # fmt: skip


def _scripted(env, seed=0):
    """Tilt until the stream runs, hold, then back upright until the pour is over."""
    obs, info = env.reset(seed=seed)
    rewards, task, shaping, phis = [], [], [], [info["potential"]]
    for k in range(600):
        a = 1.0 if k < 20 else (0.0 if k < 35 else -1.0)
        obs, r, term, trunc, info = env.step(np.array([a], np.float32))
        rewards.append(r)
        shaping.append(info["reward_shaping"])
        task.append(r - info["reward_shaping"])
        phis.append(info["potential"])
        if term or trunc:
            break
    return rewards, task, shaping, phis, term


@pytest.mark.parametrize("gamma", [0.99, 0.995, 1.0])
def test_the_shapings_discounted_sum_is_the_potentials_difference_and_the_task_reward_is_kept(
    gamma,
):
    plain = gym.make("Pour-v1", **TASK)
    shaped = SearchShaping(gym.make("Pour-v1", **TASK), gamma=gamma)
    _, task, shaping, phis, term = _scripted(shaped)
    assert term  # the scripted pour ends
    # The potential rose with the tilt, then held once liquid left the bottle.
    assert max(phis) > 0.5 and phis[-2] == pytest.approx(max(phis))
    assert phis[-1] == 0.0  # the terminal state's
    want = gamma ** len(shaping) * phis[-1] - phis[0]
    assert discounted_sum(shaping, gamma) == pytest.approx(want, abs=1e-9)
    # The env's own reward under the shaping is the plain env's, to the bit.
    plain.reset(seed=0)
    for k, r in enumerate(task):
        a = 1.0 if k < 20 else (0.0 if k < 35 else -1.0)
        _, r_plain, *_ = plain.step(np.array([a], np.float32))
        assert r == pytest.approx(r_plain, abs=1e-12)


def test_tilted_starts_decay_to_upright_and_are_seeded():
    env = TiltedStarts(gym.make("Pour-v1", **TASK), max_angle_rad=1.0, decay_steps=20)
    obs, info = env.reset(seed=5)
    first = info["start_angle_rad"]
    assert 0.0 <= first <= 1.0 and info["wrist_angle_rad"] == pytest.approx(first, abs=2e-3)
    again = TiltedStarts(gym.make("Pour-v1", **TASK), max_angle_rad=1.0, decay_steps=20)
    assert again.reset(seed=5)[1]["start_angle_rad"] == first  # the same seed, the same start
    for _ in range(10):
        env.step(np.array([0.0], np.float32))
    assert env.bound_rad == pytest.approx(0.5)
    angles = [env.reset()[1]["start_angle_rad"] for _ in range(5)]
    assert all(a <= 0.5 for a in angles)
    for _ in range(10):
        env.step(np.array([0.0], np.float32))
    assert env.bound_rad == 0.0 and env.reset()[1]["wrist_angle_rad"] == pytest.approx(0.0)
    with pytest.raises(ValueError, match="max_angle_rad must be in"):
        TiltedStarts(gym.make("Pour-v1", **TASK), max_angle_rad=2.0)


def test_a_config_names_the_devices_and_the_shaping_takes_the_learners_gamma():
    cfg = yaml.safe_load(
        """
gamma: 0.995
env_wrapper:
  - agents.training.shaping.TiltedStarts: {max_angle_rad: 0.8}
  - agents.training.shaping.SearchShaping
"""
    )
    assert devices_of(cfg) == [
        ("agents.training.shaping.TiltedStarts", {"max_angle_rad": 0.8}),
        ("agents.training.shaping.SearchShaping", {"gamma": 0.995}),
    ]
    assert devices_of({}) == []
    from agents.residual import wrapper_spec

    assert wrapper_spec(cfg) is None  # no residual among them
    with pytest.raises(ValueError, match="valid: agents.residual.ResidualAction, agents.training"):
        wrapper_spec({"env_wrapper": ["my.Wrapper"]})


def test_privileged_entries_follow_the_observation_for_the_critic_alone():
    from agents.training.privileged import n_privileged
    from agents.training.shaping import PrivilegedEntries

    env = PrivilegedEntries(gym.make("Pour-v1", **TASK, obs_action_history=2))
    n = 11 + n_privileged()
    assert env.observation_space.shape == (n,)
    obs, info = env.reset(seed=0)
    assert obs.shape == (n,) and obs[11] == pytest.approx((30.0 - info["true_height_mm"]) / 10)
    for _ in range(30):
        obs, _, _, _, info = env.step(np.array([1.0], np.float32))
    assert obs[10] == 1.0  # the env's own entries first (the last action given)
    assert obs[13] == pytest.approx(info["in_flight_ml"] / 10.0, abs=1e-5)
