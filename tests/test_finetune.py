"""PPO's updates on a policy with memory: the frame history as a training input, the
asymmetric critic beside it, and the export that ships the actor with its update count."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import pour_gym  # noqa: F401
from agents.memory import FrameHistory, ObsHistory

REPO = Path(__file__).resolve().parent.parent
TASK = {"liquid": "milk", "bottle": "small_opening", "cup": "blue", "target_height_mm": 40.0}


def test_frame_history_is_the_history_agents_input():
    """The wrapper's observation is what :class:`agents.memory.HistoryAgent` gives its policy:
    the first observation repeated at a reset, then the last ``frames``, oldest first."""
    env = FrameHistory(gym.make("Pour-v1", liquid_model="flow", **TASK), frames=3)
    assert env.observation_space.shape == (27,)
    obs, _ = env.reset(seed=2)
    hist = ObsHistory(3)
    first = obs[-9:]
    np.testing.assert_array_equal(obs, hist.reset(first))
    np.testing.assert_array_equal(obs[:9], obs[18:])  # repeated at the start
    seen = [first]
    for _ in range(5):
        obs, *_ = env.step(np.array([0.6], np.float32))
        seen.append(obs[-9:])
        np.testing.assert_array_equal(obs, hist.push(seen[-1]))
    np.testing.assert_array_equal(obs, np.concatenate(seen[-3:]))
    assert env.observation_space.contains(obs)
    with pytest.raises(ValueError, match="env's 9 entries"):
        FrameHistory(FrameHistory(gym.make("Pour-v1", liquid_model="flow"), 2), 2)


def _ft_config(tmp_path) -> Path:
    cfg = yaml.safe_load((REPO / "configs" / "ppo_dagger_ft.yml").read_text())
    cfg["Pour-v1"].update({"n_envs": 1, "n_steps": 64, "batch_size": 32, "n_epochs": 2})
    path = tmp_path / "ft.yml"
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.heavy  # a training run
def test_ppo_on_the_distilled_student_ships_its_actor_with_its_updates(tmp_path):
    """A run from ``agents/dagger`` with the config that makes ``ppo`` starts as the student
    acts (row 0 is the student's own score), its critic alone sees the privileged entries,
    PPO updates it, and the export is a plain policy on the 20 frames whose zip keeps the
    update count and acts as the trained actor does."""
    from stable_baselines3 import PPO

    from agents.loader import load_agent
    from agents.memory import HistoryAgent
    from agents.training import EVAL_TASKS, evaluate_policy_on_tasks, train
    from agents.training.asymmetric import AsymmetricPolicy
    from agents.training.export import save_actor

    out = tmp_path / "run"
    model = train(
        _ft_config(tmp_path), out, timesteps=128, workers=1, eval_freq=64,
        eval_tasks=EVAL_TASKS[:1], init=REPO / "agents" / "dagger", keep_obs_stats=True,
        critic_warmup=64, progress=False,
    )  # fmt: skip
    assert isinstance(model.policy, AsymmetricPolicy) and model.policy.actor_inputs == 180
    assert model.observation_space.shape == (180 + 14,)
    assert model._n_updates > 0
    student = load_agent("dagger")
    ref = evaluate_policy_on_tasks(student, None, "flow", {"randomize": True}, EVAL_TASKS[:1])
    rows = (out / "progress.csv").read_text().splitlines()
    row0 = dict(zip(rows[0].split(","), rows[1].split(","), strict=True))
    assert float(row0["eval_mean_abs_error_mm"]) == pytest.approx(ref["eval_mean_abs_error_mm"])
    save_actor(out / "model.zip", tmp_path / "ship" / "Pour-v1", record=tmp_path / "rec.yml")
    assert not (tmp_path / "ship" / "Pour-v1.residual.json").exists()  # a plain policy
    shipped = PPO.load(tmp_path / "ship" / "Pour-v1.zip", device="cpu")
    assert shipped._n_updates == model._n_updates and shipped.observation_space.shape == (180,)
    rec = yaml.safe_load((tmp_path / "rec.yml").read_text())
    zip_bytes = (tmp_path / "ship" / "Pour-v1.zip").read_bytes()
    assert rec["sha1"] == __import__("hashlib").sha1(zip_bytes).hexdigest()
    assert rec["n_updates"] == model._n_updates and rec["num_timesteps"] == model.num_timesteps
    agent = load_agent(f"ppo:{tmp_path / 'ship' / 'Pour-v1.zip'}")
    assert isinstance(agent, HistoryAgent) and agent.frames == 20
    trained = load_agent(f"ppo:{out / 'model.zip'}")  # the actor cut from the run's model
    env = gym.make("Pour-v1", liquid_model="flow", **TASK)
    obs, _ = env.reset(seed=5)
    a_state = t_state = None
    for _ in range(30):
        a, a_state = agent.predict(obs, state=a_state)
        t, t_state = trained.predict(obs, state=t_state)
        np.testing.assert_allclose(a, t, atol=1e-5)
        obs, *_ = env.step(a)
