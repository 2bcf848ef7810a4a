"""Residual policies: a correction on a baseline controller, trained and replayed."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import pour_gym  # noqa: F401
from agents.loader import load_agent
from agents.residual import ResidualAction, ResidualAgent, wrapper_spec
from agents.training import EVAL_TASKS, evaluate_policy_on_tasks, train
from pour_gym.task import TASK_KEYS

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "ppo_offset.yml"

TASK = EVAL_TASKS[16]  # water, text cup, 25 mm: where the baseline is least precise
OPTIONS = dict(zip(TASK_KEYS, TASK[:6], strict=True))


def _residual_config(tmp_path, scale=0.3):
    cfg = yaml.safe_load(CONFIG.read_text())
    entry = cfg["Pour-v1"]
    entry.pop("env_wrapper", None)
    entry.update({"n_steps": 256, "batch_size": 64, "n_epochs": 2})
    entry["env_wrapper"] = [
        {"agents.residual.ResidualAction": {"base": "p-controller-rate", "scale": scale}}
    ]
    path = tmp_path / "residual.yml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _episode(env, act, options=OPTIONS, key="true_height_mm"):
    """One pour of TASK (or ``options``): ``info[key]`` per step, the last observation and info."""
    obs, _ = env.reset(seed=TASK[6], options=options)
    values, done = [], False
    while not done:
        obs, _, term, trunc, info = env.step(act(obs))
        values.append(info[key])
        done = term or trunc
    return np.array(values), obs, info


def _acting(agent):
    """An agent's ``predict`` as a function of the observation, carrying its state."""
    state = {"s": None, "start": True}

    def act(obs):
        a, state["s"] = agent.predict(obs, state["s"], np.array([state["start"]]))
        state["start"] = False
        return a

    return act


class _Constant:
    """A stand-in residual policy with constant outputs (one, or a velocity and an offset)."""

    def __init__(self, *value):
        self.value = np.array(value, np.float32)
        self.seen = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.seen.append(np.array(obs))
        return np.tile(self.value, (len(obs), 1)), None


def test_zero_residual_pours_exactly_as_the_baseline():
    env = gym.make("Pour-v1", liquid_model="flow")
    ref, *_ = _episode(env, _acting(load_agent("p-controller-rate")))
    wrapped = ResidualAction(gym.make("Pour-v1", liquid_model="flow"), scale=0.3)
    assert wrapped.observation_space.shape == (10,)
    got, last, _ = _episode(wrapped, lambda obs: np.zeros(1, np.float32))
    np.testing.assert_array_equal(got, ref)
    assert last.shape == (10,) and last[-1] == -1.0  # the baseline's rotate-back, observed
    # The agent that replays a residual policy is the same pour.
    agent = ResidualAgent(_Constant(0.0), "p-controller-rate", 0.3)
    got, *_ = _episode(gym.make("Pour-v1", liquid_model="flow"), _acting(agent))
    np.testing.assert_array_equal(got, ref)


def test_residual_moves_the_command_by_scale_and_clips():
    agent = ResidualAgent(_Constant(1.0), "p-controller-rate", 0.25)
    obs = np.zeros(9, np.float32)  # nothing seen yet: the baseline searches
    base, _ = load_agent("p-controller-rate").predict(obs)
    act, _ = agent.predict(obs)
    assert act.shape == (1,) and act[0] == pytest.approx(base[0] + 0.25)
    assert agent.policy.seen[0].shape == (1, 10) and agent.policy.seen[0][0, 9] == base[0]
    agent = ResidualAgent(_Constant(1.0), "p-controller-rate", 2.0)
    assert agent.predict(obs)[0][0] == 1.0
    with pytest.raises(ValueError, match=r"scale must be in \[0, 2\]"):
        ResidualAction(gym.make("Pour-v1", liquid_model="flow"), scale=2.5)
    with pytest.raises(ValueError, match="needs scale > 0 or target_offset_mm > 0"):
        ResidualAction(gym.make("Pour-v1", liquid_model="flow"), scale=0.0)


def test_target_offset_moves_the_baselines_target_exactly():
    """Offset action 0.5 of 3 mm: the wrist moves as under the baseline asked for a target
    1.5 mm lower (the env's physics and sensing do not depend on the target; to float32
    rounding of the shifted remaining height), the env still scores against its own target;
    the agent replays it; no offset: 1 action."""
    low = {**OPTIONS, "target_height_mm": TASK[4] - 1.5}
    wrist = "wrist_angle_rad"
    ref, _, ref_info = _episode(
        gym.make("Pour-v1", liquid_model="flow"), _acting(load_agent("p-controller")), low, wrist
    )
    env = ResidualAction(gym.make("Pour-v1", liquid_model="flow"), "p-controller", 0.3, 1.0, 3.0)
    assert env.action_space.shape == (2,)
    got, _, info = _episode(env, lambda obs: np.array([0.0, 0.5], np.float32), OPTIONS, wrist)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-7)
    assert info["true_height_mm"] == pytest.approx(ref_info["true_height_mm"], abs=1e-5)
    assert info["target_height_mm"] == TASK[4] and info["target_offset_mm"] == 1.5
    agent = ResidualAgent(_Constant(0.0, 0.5), "p-controller", 0.3, 3.0)
    got, *_ = _episode(gym.make("Pour-v1", liquid_model="flow"), _acting(agent), OPTIONS, wrist)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-7)
    # Offset only (scale 0): one action, the offset; the wrist command is the baseline's.
    env = ResidualAction(gym.make("Pour-v1", liquid_model="flow"), "p-controller", 0.0, 1.0, 3.0)
    assert env.action_space.shape == (1,)
    got, _, info = _episode(env, lambda obs: np.array([0.5], np.float32), OPTIONS, wrist)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-7)
    assert info["target_offset_mm"] == 1.5
    agent = ResidualAgent(_Constant(0.5), "p-controller", 0.0, 3.0)
    got, *_ = _episode(gym.make("Pour-v1", liquid_model="flow"), _acting(agent), OPTIONS, wrist)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-7)
    plain = ResidualAction(gym.make("Pour-v1", liquid_model="flow"), "p-controller")
    assert plain.action_space.shape == (1,)
    with pytest.raises(ValueError, match=r"target_offset_mm must be in \[0, 20\] mm"):
        ResidualAction(gym.make("Pour-v1", liquid_model="flow"), target_offset_mm=-1.0)


def test_time_weight_reweights_only_the_time_term():
    from pour_gym.task import REWARD_TERMS

    for w in (1.0, 0.25):
        env = ResidualAction(gym.make("Pour-v1", liquid_model="flow"), time_weight=w)
        env.reset(seed=1, options=OPTIONS)
        done, others = False, 0.0
        while not done:  # the whole pour: the other terms move too
            _, reward, term, trunc, info = env.step(np.zeros(1, np.float32))
            terms = {k: info[k] for k in REWARD_TERMS}
            assert terms["reward_time"] < 0.0
            expect = sum(terms.values()) - (1.0 - w) * terms["reward_time"]
            assert reward == pytest.approx(expect, abs=1e-9)
            others += abs(sum(terms.values()) - terms["reward_time"])
            done = term or trunc
        assert others > 1.0
    with pytest.raises(ValueError, match=r"time_weight must be in \[0, 1\]"):
        ResidualAction(gym.make("Pour-v1", liquid_model="flow"), time_weight=1.5)


def test_train_residual_run_loads_as_an_agent(tmp_path):
    cfg = _residual_config(tmp_path, scale=0.2)
    out = tmp_path / "run"
    train(cfg, out, timesteps=256, workers=1, seed=4, eval_tasks=[TASK])
    assert json.loads((out / "residual.json").read_text()) == {
        "base": "p-controller-rate",
        "scale": 0.2,
    }
    rows = (out / "progress.csv").read_text().splitlines()
    assert rows[1].startswith("0,")  # the untrained policy, i.e. the baseline, first
    agent = load_agent(f"ppo:{out}")
    assert isinstance(agent, ResidualAgent) and agent.scale == 0.2
    act, _ = agent.predict(np.zeros(9, np.float32))
    assert act.shape == (1,)
    # Replayed by the loader (its numpy actor: float32 sums), the policy scores what the
    # training's evaluation (torch) scored.
    res = evaluate_policy_on_tasks(
        agent.policy.model,
        agent.policy.vecnormalize,
        "flow",
        tasks=[TASK],
        residual={"base": "p-controller-rate", "scale": 0.2},
    )
    heights, *_ = _episode(gym.make("Pour-v1", liquid_model="flow"), _acting(agent))
    assert abs(heights[-1] - TASK[4]) == pytest.approx(res["eval_mean_abs_error_mm"], abs=1e-3)
    # Without its residual.json the policy cannot be replayed: one clear error.
    (out / "residual.json").unlink()
    with pytest.raises(ValueError, match="no residual.json"):
        load_agent(f"ppo:{out / 'model.zip'}")


def test_residual_config_errors(tmp_path):
    assert wrapper_spec({}) is None
    assert wrapper_spec({"env_wrapper": "agents.residual.ResidualAction"}) == (
        "agents.residual.ResidualAction",
        {},
    )
    with pytest.raises(ValueError, match="not supported; valid: agents.residual.ResidualAction"):
        wrapper_spec({"env_wrapper": ["rl_zoo3.wrappers.TimeFeatureWrapper"]})
    cfg = _residual_config(tmp_path)
    with pytest.raises(ValueError, match="not with a residual env_wrapper"):
        train(cfg, tmp_path / "a", timesteps=256, pretrain="p-controller-rate")
    assert not (tmp_path / "a").exists()
    bad = yaml.safe_load(cfg.read_text())
    bad["Pour-v1"]["env_wrapper"][0]["agents.residual.ResidualAction"]["base"] = "teacher"
    cfg.write_text(yaml.safe_dump(bad))
    with pytest.raises(ValueError, match="unknown controller 'teacher'; valid: p-controller,"):
        train(cfg, tmp_path / "b", timesteps=256)
    assert not (tmp_path / "b").exists()
