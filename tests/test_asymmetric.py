"""The asymmetric critic: the critic sees the simulation's state, the policy never does."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
import yaml

import pour_gym  # noqa: F401
from agents.residual import ResidualAction
from agents.training import EVAL_TASKS, evaluate_policy_on_tasks, train
from agents.training.privileged import PRIVILEGED, n_privileged

REPO = Path(__file__).resolve().parent.parent
ONE_TASK = EVAL_TASKS[:1]


def _asym_config(tmp_path) -> Path:
    cfg = yaml.safe_load((REPO / "configs" / "ppo.yml").read_text())
    entry = cfg["Pour-v1"]
    entry.update(
        {
            "n_steps": 256,
            "batch_size": 64,
            "n_epochs": 2,
            "policy": "agents.training.asymmetric.AsymmetricPolicy",
        }
    )
    entry["env_wrapper"][0]["agents.residual.ResidualAction"]["privileged"] = True
    entry["policy_kwargs"] = "dict(net_arch=[32, 32], log_std_init=-3.0, actor_inputs=10)"
    path = tmp_path / "asym.yml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_privileged_entries_are_the_simulation_state():
    env = ResidualAction(
        gym.make("Pour-v1", liquid_model="flow"), base="p-controller", privileged=True
    )
    obs, info = env.reset(seed=4, options={"liquid": "milk", "cup": "text", "target_height_mm": 40})
    assert obs.shape == env.observation_space.shape == (10 + n_privileged(),)
    names = [n for n, _ in PRIVILEGED]
    scale = dict(PRIVILEGED)
    heights = [info["true_height_mm"]]
    for _ in range(400):
        obs, _, term, trunc, info = env.step(np.array([0.5], np.float32))
        heights.append(info["true_height_mm"])
        if term or trunc or heights[-1] > 10.0:
            break
    priv = obs[10:]
    assert heights[-1] > 1.0  # poured: the entries below are not all at their start values
    rem = priv[names.index("true_remaining_mm")] * scale["true_remaining_mm"]
    assert rem == pytest.approx(40.0 - info["true_height_mm"], abs=1e-3)
    rate = priv[names.index("true_rate_mm_s")] * scale["true_rate_mm_s"]
    dt = env.unwrapped.world.control_dt
    assert rate == pytest.approx((heights[-1] - heights[-2]) / dt, rel=1e-4, abs=1e-4)
    assert priv[names.index("bottle_ml")] * 100.0 == pytest.approx(info["bottle_ml"], rel=1e-5)
    onehot = priv[len(PRIVILEGED) :]
    assert onehot.sum() == 3.0  # one liquid, one bottle, one cup
    # The policy's own entries are those of the plain wrapper on the same pour.
    plain = ResidualAction(gym.make("Pour-v1", liquid_model="flow"), base="p-controller")
    o2, _ = plain.reset(seed=4, options={"liquid": "milk", "cup": "text", "target_height_mm": 40})
    o1, _ = env.reset(seed=4, options={"liquid": "milk", "cup": "text", "target_height_mm": 40})
    np.testing.assert_array_equal(o1[:10], o2)


def test_asymmetric_training_ships_an_actor_that_never_sees_the_state(tmp_path):
    """A run with the asymmetric critic: its actor's action does not move with the privileged
    entries (the critic's value does), and the loader replays it as a plain policy on the 10
    entries with the same actions and the same held-out score."""
    from stable_baselines3 import PPO

    from agents.loader import load_sb3

    out = tmp_path / "run"
    model = train(_asym_config(tmp_path), out, timesteps=512, workers=1, eval_tasks=ONE_TASK)
    assert type(model.policy).__name__ == "AsymmetricPolicy"
    rng = np.random.default_rng(0)
    x = rng.normal(size=(8, 10 + n_privileged())).astype(np.float32)
    y = x.copy()
    y[:, 10:] = rng.normal(size=(8, n_privileged()))
    a_x, _ = model.predict(x, deterministic=True)
    a_y, _ = model.predict(y, deterministic=True)
    np.testing.assert_array_equal(a_x, a_y)
    v_x = model.policy.predict_values(th.as_tensor(x))
    v_y = model.policy.predict_values(th.as_tensor(y))
    assert (v_x - v_y).abs().max().item() > 1e-6  # the critic does take them
    agent = load_sb3(out / "model.zip")
    plain = agent.policy.model
    assert isinstance(plain, PPO) and type(plain.policy).__name__ == "ActorCriticPolicy"
    assert plain.observation_space.shape == (10,)
    a_p, _ = plain.predict(x[:, :10], deterministic=True)
    np.testing.assert_array_equal(a_p, a_x)
    # Written as a plain policy (what ships): PPO.load, no class of ours, the same actions.
    from agents.training.export import main as export_main

    assert export_main([str(out / "model.zip"), str(tmp_path / "ship" / "Pour-v1")]) == 0
    shipped = PPO.load(tmp_path / "ship" / "Pour-v1.zip", device="cpu")
    assert type(shipped.policy).__name__ == "ActorCriticPolicy"
    assert shipped.num_timesteps == model.num_timesteps == 512  # the checkpoint's count
    np.testing.assert_array_equal(shipped.predict(x[:, :10], deterministic=True)[0], a_x)
    kw = json.loads((tmp_path / "ship" / "Pour-v1.residual.json").read_text())
    assert (
        "privileged" not in kw
        and kw["base"] == "p-controller-rate:kh=0.3,kv=0.02,search_speed=0.08"
    )
    reloaded = load_sb3(tmp_path / "ship" / "Pour-v1.zip")
    np.testing.assert_array_equal(
        reloaded.policy.vecnormalize.obs_rms.mean, agent.policy.vecnormalize.obs_rms.mean
    )
    # A plain policy is refused (exit code 2), as is a missing file.
    assert export_main([str(tmp_path / "ship" / "Pour-v1.zip"), str(tmp_path / "y")]) == 2
    assert export_main([str(tmp_path / "missing.zip"), str(tmp_path / "y")]) == 2
    # The replayed agent scores the run's last evaluation.
    last = (out / "progress.csv").read_text().splitlines()[-1].split(",")
    residual = json.loads((out / "residual.json").read_text())
    residual.pop("privileged")
    res = evaluate_policy_on_tasks(
        plain, agent.policy.vecnormalize, "flow", tasks=ONE_TASK, residual=residual
    )
    # (To float32 rounding: the plain policy's first layer is the asymmetric one's columns.)
    assert res["eval_mean_abs_error_mm"] == pytest.approx(float(last[2]), abs=1e-6)


def test_asymmetric_run_starts_from_a_plain_policy(tmp_path):
    """``--init`` from the shipped (plain) policy: the actor keeps the shipped weights and sees
    only the first 10 entries (the rest masked to 0), so the run's first row is the shipped
    policy's score; the critic takes the privileged entries too."""
    from agents.loader import SHIPPED_RESIDUAL, load_agent

    cfg = yaml.safe_load(_asym_config(tmp_path).read_text())
    cfg["Pour-v1"]["policy_kwargs"] = (
        "dict(net_arch=[128, 128], log_std_init=-3.0, actor_inputs=10)"
    )
    path = tmp_path / "asym128.yml"
    path.write_text(yaml.safe_dump(cfg))
    shipped = load_agent("ppo-residual").policy
    residual = json.loads(Path(SHIPPED_RESIDUAL).with_suffix(".residual.json").read_text())
    ref = evaluate_policy_on_tasks(
        shipped.model, shipped.vecnormalize, "flow", tasks=ONE_TASK, residual=residual
    )
    out = tmp_path / "ft"
    model = train(path, out, timesteps=256, workers=1, eval_tasks=ONE_TASK, init=SHIPPED_RESIDUAL)
    first = (out / "progress.csv").read_text().splitlines()[1].split(",")
    # Equal up to rounding, not to the bit: the masked actor's first layer sums 10 + n terms
    # (the zeroed ones add nothing), the plain one 10, and on some CPUs (AVX2: 8 lanes) the
    # blocked sums round differently (1e-7 mm measured); a changed actor moves it by far more.
    assert float(first[2]) == pytest.approx(ref["eval_mean_abs_error_mm"], abs=1e-5)
    w = model.policy.state_dict()["mlp_extractor.value_net.0.weight"]
    assert w.shape[1] == 10 + n_privileged()


def test_a_run_from_an_asymmetric_policy_keeps_its_critic_and_its_statistics(tmp_path):
    """``--init`` from a run with the asymmetric critic starts from the whole model (the critic
    and its privileged inputs too), and ``--keep-obs-stats`` leaves the start's observation
    statistics as they were."""
    import pickle

    from stable_baselines3 import PPO

    cfg = _asym_config(tmp_path)
    first = tmp_path / "first"
    train(cfg, first, timesteps=256, workers=1, eval_tasks=ONE_TASK)
    start = PPO.load(first / "model.zip", device="cpu")
    with open(first / "vecnormalize.pkl", "rb") as fh:
        stats = pickle.load(fh).obs_rms
    second = tmp_path / "second"
    model = train(
        cfg,
        second,
        timesteps=256,
        workers=1,
        eval_tasks=ONE_TASK,
        init=first / "model.zip",
        keep_obs_stats=True,
    )
    # Row 0 is the start's score; the critic's privileged weights moved from the start's (a
    # few Adam steps of 5e-5 at most), not from zero.
    assert (second / "progress.csv").read_text().splitlines()[1].split(",")[0] == "0"
    key = "mlp_extractor.value_net.0.weight"
    w0 = start.policy.state_dict()[key][:, 10:]
    w1 = model.policy.state_dict()[key][:, 10:]
    assert w0.abs().max().item() > 0.05
    assert (w1 - w0).abs().max().item() < 0.01
    with open(second / "vecnormalize.pkl", "rb") as fh:
        kept = pickle.load(fh).obs_rms
    np.testing.assert_array_equal(kept.mean, stats.mean)
    np.testing.assert_array_equal(kept.var, stats.var)
    with pytest.raises(ValueError, match="--keep-obs-stats"):
        train(cfg, tmp_path / "x", timesteps=256, keep_obs_stats=True)
