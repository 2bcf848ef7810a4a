"""Fuzz and soak: seeded random tasks under several policies; nothing may crash or go out of
bounds, mass is conserved, every episode ends."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import pour_gym
from agents.p_controller import PController
from pour_gym.task import REWARD_TERMS

INFO_KEYS = {
    "true_height_mm",
    "estimated_height_mm",
    "raw_height_mm",
    "measured_height_mm",
    "target_height_mm",
    "bottle_ml",
    "cup_ml",
    "in_flight_ml",
    "spilled_ml",
    "wrist_angle_rad",
    "liquid",
    "bottle",
    "cup",
    "initial_volume_ml",
    "initial_cup_height_mm",
    "is_success",
    *REWARD_TERMS,
}
POLICIES = ("random", "bang_bang", "scripted", "p_controller")


def _policy(name: str, rng: np.random.Generator):
    """A policy as a function (obs, step) -> action."""
    if name == "random":
        return lambda obs, k: rng.uniform(-1, 1, 1).astype(np.float32)
    if name == "bang_bang":
        period = int(rng.integers(3, 15))
        return lambda obs, k: np.array([1.0 if (k // period) % 2 == 0 else -1.0], np.float32)
    if name == "scripted":
        tilt = int(rng.integers(10, 40))
        return lambda obs, k: np.array([0.4 if k < tilt else -1.0], np.float32)
    pc, state = PController(), [None]

    def act(obs, k):
        a, state[0] = pc.predict(obs, state[0])
        return a

    return act


def _check_step(env, obs, reward, info, total_ml):
    assert np.all(np.isfinite(obs)), obs
    assert env.observation_space.contains(obs), obs
    assert np.isfinite(reward)
    assert INFO_KEYS <= set(info), INFO_KEYS - set(info)
    s = info["bottle_ml"] + info["in_flight_ml"] + info["cup_ml"] + info["spilled_ml"]
    assert abs(s - total_ml) < 1e-9, (s, total_ml)


def _episode(env, seed, policy_name, rng, max_steps):
    """One episode to its end; returns (steps, terminated, truncated) as the env reported them."""
    obs, info = env.reset(seed=seed)
    cup = pour_gym.get_cup(info["cup"])
    total = info["initial_volume_ml"] + float(cup.volume_ml(info["initial_cup_height_mm"]))
    _check_step(env, obs, 0.0, info, total)
    policy = _policy(policy_name, rng)
    for k in range(max_steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs, k))
        _check_step(env, obs, reward, info, total)
        if terminated or truncated:
            return k + 1, terminated, truncated
    return max_steps, False, False


def _fuzz(liquid_model: str, episodes: int, short_steps: int, seed: int = 0) -> dict:
    """``episodes`` episodes: most cut at ``short_steps`` by a time limit, every 10th run to
    the registration's 600-step limit. Returns what the envs did, counted from their own
    answers: ``resets`` (calls that returned), ``steps``, ``terminated`` and ``truncated``
    (episodes that ended so), ``full_steps`` (the steps of the full-length episodes)."""
    rng = np.random.default_rng(seed)
    envs = {
        (drop, full): gym.make(
            "Pour-v1",
            liquid_model=liquid_model,
            sensor_dropout=drop,
            max_episode_steps=600 if full else short_steps,
        )
        for drop in (0.0, 0.3)
        for full in (False, True)
    }
    count = dict.fromkeys(("resets", "steps", "terminated", "truncated", "full_steps"), 0)
    try:
        for i in range(episodes):
            full = i % 10 == 0
            env = envs[(0.3 if i % 2 else 0.0, full)]
            seed_i = int(rng.integers(2**31 - 1))
            n, term, trunc = _episode(env, seed_i, POLICIES[i % 4], rng, 700)
            assert term or trunc, f"episode {i} (seed {seed_i}) did not end in 700 steps"
            count["resets"] += 1
            count["steps"] += n
            count["terminated"] += int(term)
            count["truncated"] += int(trunc and not term)
            count["full_steps"] += n if full else 0
    finally:
        for env in envs.values():
            env.close()
    return count


@pytest.mark.parametrize(
    "seed, kwargs",
    [(956138368, {}), (100085, {}), (753513108, {"sensor_dropout": 0.3})],
)
def test_seeds_that_crashed_the_cup_detection_run_to_the_end(seed, kwargs):
    env = gym.make("Pour-v1", liquid_model="flow", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the cup is found: no "not found" warning either
        obs, info = env.reset(seed=seed)
    pc, state, done, steps = PController(), None, False, 0
    while not done:
        action, state = pc.predict(obs, state)
        obs, _, term, trunc, info = env.step(action)
        done, steps = term or trunc, steps + 1
    assert term and not trunc, info
    env.close()


def _assert_fuzzed(count: dict, episodes: int, min_steps: int, both_endings: bool) -> None:
    """Every episode was reset and ended (by termination and by the time limit, with
    ``both_endings``), over at least ``min_steps`` steps."""
    assert count["resets"] == count["terminated"] + count["truncated"] == episodes, count
    assert count["truncated"] > 0 and (count["terminated"] > 0 or not both_endings), count
    assert count["steps"] >= min_steps, count


@pytest.mark.heavy
def test_fuzz_flow_liquid():
    count = _fuzz("flow", episodes=500, short_steps=40)
    _assert_fuzzed(count, 500, 40_000, both_endings=True)
    assert count["full_steps"] >= 50 * 300, count  # the 50 full episodes ran far past 40 steps


@pytest.mark.heavy
def test_fuzz_particle_liquid_short():
    count = _fuzz("particles", episodes=8, short_steps=15, seed=1)
    _assert_fuzzed(count, 8, 7 * 15 + 100, both_endings=False)
    assert count["full_steps"] >= 100, count


@pytest.mark.slow
def test_soak_flow_1e5_steps():
    count = _fuzz("flow", episodes=2400, short_steps=40, seed=2)
    _assert_fuzzed(count, 2400, 100_000, both_endings=True)


@pytest.mark.slow
def test_soak_subproc_vec_env_2e4_steps():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env(
        "pour_gym:Pour-v1",
        n_envs=2,
        seed=3,
        vec_env_cls=SubprocVecEnv,
        env_kwargs={"liquid_model": "flow"},
    )
    rng = np.random.default_rng(3)
    obs = venv.reset()
    dones = 0
    for _ in range(10_000):
        obs, rew, done, infos = venv.step(rng.uniform(-1, 1, (2, 1)).astype(np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
        dones += int(done.sum())
    venv.close()
    assert dones > 0


def test_cup_out_of_view_starts_an_episode_without_measurements(monkeypatch):
    """A reset in which the cup cannot be found warns once and runs on, measurement_valid 0."""
    from pour_gym.env import OBS_INDEX
    from pour_gym.sensing import perception

    def blind(self, frame, rng):
        raise perception.CupNotFound("no cup rim found")

    monkeypatch.setattr(perception.LiquidHeightEstimator, "find_cup", blind)
    env = gym.make("Pour-v1", liquid_model="flow", liquid="milk", cup="blue")
    with pytest.warns(RuntimeWarning, match="cup was not found") as rec:
        obs, info = env.reset(seed=0)
    assert len(rec) == 1 and "milk" in str(rec[0].message) and "seed 0" in str(rec[0].message)
    for _ in range(30):
        obs, *_ = env.step(np.array([0.5], np.float32))
        assert obs[OBS_INDEX["measurement_valid"]] == 0.0
    env.close()
