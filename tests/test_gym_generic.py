"""Gymnasium's own generic env tests (its ``tests/envs/test_envs.py``: the env checker, the
determinism of a seeded rollout, the render modes, pickling) run on Pour-v1, and a pickled env
that had already stepped stepping on identically."""

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import pour_gym  # noqa: F401

#: A fixed task, so that a rollout needs no draws of the task (the seeded ones are tested too).
TASK = dict(
    liquid="water",
    bottle="small_opening",
    cup="blue",
    initial_volume_ml=400.0,
    target_height_mm=40.0,
)
#: Tilt on past the stream's onset, then back: the liquid in flight and in the cup.
SCRIPT = [1.0] * 16 + [0.3] * 6 + [-1.0] * 4


@pytest.mark.parametrize("liquid_model", ["flow", "particles"])
def test_the_env_checker_passes_without_warnings(liquid_model):
    env = gym.make("Pour-v1", liquid_model=liquid_model, disable_env_checker=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert not [str(w.message) for w in caught], [str(w.message) for w in caught]
    env.close()


def test_a_seeded_rollout_is_deterministic():
    """gymnasium's ``test_env_determinism_rollout``: two envs, one seed, the same sampled
    actions: the same observations, rewards, ends and infos, step for step."""
    envs = [gym.make("Pour-v1", liquid_model="flow") for _ in range(2)]
    first = [e.reset(seed=7) for e in envs]
    assert data_equivalence(first[0], first[1], exact=True)
    envs[0].action_space.seed(7)
    for _ in range(60):
        action = envs[0].action_space.sample()
        a, b = (e.step(action) for e in envs)
        assert data_equivalence(a, b, exact=True), (a, b)
        if a[2] or a[3]:
            break
    for e in envs:
        e.close()


@pytest.mark.parametrize("mode", [None, "rgb_array"])
def test_each_render_mode_renders(mode):
    env = gym.make("Pour-v1", liquid_model="flow", render_mode=mode)
    assert mode in [None, *env.metadata["render_modes"]]
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    if mode is None:
        assert frame is None
    else:
        assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
        assert frame.std() > 0  # a scene, not a blank image
    env.close()


def _stepped(liquid_model: str, steps: int):
    env = gym.make("Pour-v1", liquid_model=liquid_model, **TASK)
    env.reset(seed=3)
    for a in SCRIPT[:steps]:
        env.step(np.array([a], np.float32))
    return env


@pytest.mark.parametrize("liquid_model,steps", [("flow", 20), ("particles", 16)])
def test_a_pickled_stepped_env_steps_on_identically(liquid_model, steps):
    """Pickled mid-pour (liquid in flight), the copy steps on as the env does, to the bit, and
    ``copy.deepcopy`` too; closing the copy leaves the env's scene rendering."""
    env = _stepped(liquid_model, steps)
    clone = pickle.loads(pickle.dumps(env))
    deep = copy.deepcopy(env)
    assert clone.unwrapped.world.scene is not env.unwrapped.world.scene
    for a in [0.3, 0.3, -1.0, -1.0, -1.0, 0.0]:
        act = np.array([a], np.float32)
        out = env.step(act)
        for other in (clone, deep):
            got = other.step(act)
            assert data_equivalence(out, got, exact=True), (out, got)
    assert env.unwrapped.world.liquid.volumes().flight_ml >= 0.0
    clone.close()
    deep.close()
    env.step(np.array([0.0], np.float32))
    scene = env.unwrapped.world.scene
    rgb, _, seg = scene.render(
        32,
        24,
        scene.view_matrix((-0.25, 0, 0.75), (0, 0, 0), (1, 0, 0)),
        scene.projection_matrix(-0.1, 0.1, -0.1, 0.1, 0.3, 2.0),
    )
    assert {0, 1} <= set(np.unique(seg))  # the table and the cup, seen from the camera
    env.close()


def test_gymnasiums_pickle_check_resets_alike():
    """gymnasium's ``test_pickle_env``: a fresh env and its pickle reset and step alike."""
    env = gym.make("Pour-v1", liquid_model="flow")
    clone = pickle.loads(pickle.dumps(env))
    assert data_equivalence(env.reset(seed=1), clone.reset(seed=1))
    action = env.action_space.sample()
    assert data_equivalence(env.step(action), clone.step(action))
    env.close()
    clone.close()
