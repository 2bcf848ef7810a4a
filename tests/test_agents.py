"""The agents: the paper's P-controller, our variants of it, and the agent loader."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.loader import load_agent
from agents.p_controller import LeadController, PController, RateController
from pour_gym.commands.evaluate import PourSpec, run_pour

REPO = Path(__file__).resolve().parent.parent


def _obs(est=0.0, rate=0.0, target=40.0, angle=0.5, valid=1.0, age=0.0):
    return np.array([est, rate, target, target - est, angle, 0.0, valid, age, 0.0], np.float32)


@pytest.mark.parametrize(
    "pc",
    [PController(), PController.rate_cascade(), PController.anticipating()],
    ids=["paper", "rate", "lead"],
)
def test_policy_rules_and_call_shape(pc):
    a, s = pc.predict(_obs(valid=0.0, age=0.5))
    assert a.shape == (1,) and a[0] == pytest.approx(pc.search_speed)  # nothing seen: slow
    a, s = pc.predict(_obs(est=10.0, rate=5.0, valid=0.0, age=0.2))
    assert a[0] == 0.0  # no fresh measurement: hold
    a, s = pc.predict(_obs(est=6.0, rate=0.0, valid=0.0, age=pc.hold_timeout_s + 0.1))
    assert a[0] == pytest.approx(pc.search_speed)  # held too long: search again
    a, s = pc.predict(_obs(est=40.5, rate=5.0))  # past the target: both stop
    assert a[0] == -1.0 and s[0]  # target reached: back to the start, latched
    a, s = pc.predict(_obs(est=20.0, rate=5.0), state=s)
    assert a[0] == -1.0
    a, s = pc.predict(_obs(est=20.0, rate=5.0), state=s, episode_start=np.array([True]))
    assert a[0] != -1.0  # a new episode clears the latch
    far = pc.predict(_obs(est=5.0, rate=10.0))[0][0]
    near = pc.predict(_obs(est=30.0, rate=10.0))[0][0]
    assert far > near  # proportional to the remaining height
    batch, _ = pc.predict(np.stack([_obs(), _obs(est=39.0)]))
    assert batch.shape == (2, 1)
    d, _ = pc.predict({"state": _obs(), "depth": np.zeros((64, 64), np.float32)})
    assert d.shape == (1,)


# One pour per cup, water and milk, flow liquid, the env's default loop delay.
CASES = [
    PourSpec("t", f"{liq}/{cup}", liq, "small_opening", cup, 400.0, 40.0, 0.0, 7 + i)
    for i, (liq, cup) in enumerate(
        (liq, cup) for liq in ("water", "milk") for cup in ("blue", "text", "patterned")
    )
]


@pytest.fixture(scope="module")
def baseline_rows():
    return {
        a: {c.condition: run_pour(c, a, "flow") for c in CASES}
        for a in ("p-controller", "p-controller-rate", "p-controller-lead")
    }


def test_papers_controller_pours_to_target_and_over_pours_milk(baseline_rows):
    for cond, row in baseline_rows["p-controller"].items():
        assert row["terminated"] and row["spill_ml"] == 0.0, row
        # Every pour over-pours (Sec. 4.1: "in almost all cases"): the stop comes late (the
        # loop delay) and the bottle still pours at its angle.
        assert row["error_mm"] > 0.0, row
        if cond == "milk/text":
            # The narrow cup shows the thick stream of a full pour against few floor points:
            # the reading swings while it lands, and the level rises fastest per ml there.
            assert row["error_mm"] <= 10.0, row
        elif cond.startswith("milk"):
            assert row["error_mm"] <= 5.0, row
        elif cond == "water/text":
            # The narrow cup with its refracted floor: water is seen late and the late stop
            # adds the most mm per ml there (the grid's mean in that cup is +11 mm).
            assert row["error_mm"] <= 15.0, row
        else:
            # Water's heights are noisier (Eq. 1 magnifies the noise ~4x): the filter lags more.
            assert row["error_mm"] <= 8.0, row


def test_rate_cascade_pours_to_target(baseline_rows):
    for cond, row in baseline_rows["p-controller-rate"].items():
        assert row["terminated"] and row["spill_ml"] == 0.0, row
        if cond.startswith("milk"):
            assert row["abs_error_mm"] <= 3.0, row
        elif cond != "water/text":
            assert row["abs_error_mm"] <= 5.0, row
        else:
            assert 0.0 < row["error_mm"] <= 15.0, row  # late, as every controller there


def test_papers_controller_never_turns_back_before_the_target():
    pc, rate = PController(), PController.rate_cascade()
    rising_fast = _obs(est=30.0, rate=25.0)  # 10 mm to go, rising faster than desired
    assert pc.predict(rising_fast)[0][0] >= 0.0  # the paper's: tilts on (slowly)
    assert rate.predict(rising_fast)[0][0] < 0.0  # ours: turns back so the flow dies down


def test_anticipating_controller_pours_to_target_but_milk_in_the_text_cup(baseline_rows):
    for cond, row in baseline_rows["p-controller-lead"].items():
        assert row["terminated"] and row["spill_ml"] == 0.0, row
        if cond != "milk/text":
            assert row["abs_error_mm"] <= 5.0, row
        else:
            # Its known failure: the thick milk stream the camera sees in the narrow cup reads
            # high while it lands, and the anticipating law takes the jump for the level's
            # rise and stops early (docs/fidelity.md, Limitations).
            assert row["error_mm"] < -5.0, row


#: The bias of the anticipating cascade for water in the narrow text cup, mm (the mean of
#: seeds 20-27; its standard error is ~0.6 mm): none since the camera sees water when it lands
#: (Pour-v1; it was +6.3 mm with v0's camera, which saw water there late). Held in a band on
#: both sides, so a worse bias and a bias of the other sign both show.
TEXT_CUP_BIAS_MM = 0.07


def test_anticipating_controller_bias_for_water_in_the_text_cup_is_the_known_one():
    """The mean signed error of 8 pours within 2 mm of :data:`TEXT_CUP_BIAS_MM`."""
    errs = [
        run_pour(
            PourSpec("t", "water/text", "water", "small_opening", "text", 400.0, 40.0, 0.0, s),
            "p-controller-lead",
            "flow",
        )["error_mm"]
        for s in range(20, 28)
    ]
    assert abs(np.mean(errs) - TEXT_CUP_BIAS_MM) <= 2.0, (np.mean(errs), errs)


def test_agent_specs_and_bad_ones(tmp_path):
    assert isinstance(load_agent("p-controller"), PController)
    assert isinstance(load_agent("p-controller-rate"), RateController)
    assert isinstance(load_agent("p-controller-lead"), LeadController)
    assert load_agent("p-controller:kp=0.001").kp == 0.001
    assert load_agent("p-controller-rate:kh=0.9").kh == 0.9
    with pytest.raises(ValueError, match="bad p-controller option 'foo=1'; valid: key=value"):
        load_agent("p-controller:foo=1")
    with pytest.raises(ValueError, match="must be a number"):
        load_agent("p-controller:kp=fast")
    with pytest.raises(ValueError, match="unknown agent 'pid'; valid: p-controller"):
        load_agent("pid")
    with pytest.raises(FileNotFoundError, match="not found"):
        load_agent(f"ppo:{tmp_path / 'missing.zip'}")
    junk = tmp_path / "junk.zip"
    junk.write_text("not a model")
    with pytest.raises(ValueError, match="is not a stable-baselines3 PPO zip"):
        load_agent(f"ppo:{junk}")


def test_only_the_lead_controller_anticipates():
    paper, rate, lead = PController(), PController.rate_cascade(), PController.anticipating()
    near = _obs(est=38.5, rate=10.0)  # 1.5 mm to go, rising 10 mm/s
    assert paper.predict(near)[0][0] != -1.0  # the paper's pours on until it sees the target
    assert rate.predict(near)[0][0] != -1.0
    assert lead.predict(near)[0][0] == -1.0  # ours stops early by 1 mm + 0.3 s x rate


def test_rate_floor_keeps_the_cascade_pouring_up_to_the_stop():
    # 0.5 mm to go, rising 3 mm/s: the plain cascade wants 0.15 mm/s and tilts back; with a
    # 4 mm/s floor it still tilts on, until the target (then it stops like the plain one).
    near = _obs(est=39.5, rate=3.0)
    plain, floored = RateController(), RateController(min_rate_mm_s=4.0)
    assert plain.predict(near)[0][0] < 0.0 < floored.predict(near)[0][0]
    assert floored.predict(near)[0][0] == pytest.approx(floored.kv * (4.0 - 3.0), rel=1e-6)
    far = _obs(est=10.0, rate=3.0)  # far from the target the floor is not what binds
    assert floored.predict(far)[0][0] == plain.predict(far)[0][0]
    assert floored.predict(_obs(est=40.5, rate=3.0))[0][0] == -1.0


SHIPPED_TASKS = [
    PourSpec("t", "milk/blue", "milk", "small_opening", "blue", 400.0, 40.0, 0.0, 21),
    PourSpec("t", "water/blue", "water", "small_opening", "blue", 350.0, 30.0, 0.0, 22),
    PourSpec(
        "t", "oj/patterned", "orange_juice", "small_opening", "patterned", 400.0, 50.0, 0.0, 23
    ),
    PourSpec("t", "cw/blue", "carbonated_water", "small_opening", "blue", 450.0, 50.0, 0.0, 24),
    PourSpec("t", "oil/text", "olive_oil", "small_opening", "text", 450.0, 60.0, 0.0, 25),
    PourSpec("t", "water/wide", "water", "wide_opening", "blue", 500.0, 35.0, 0.0, 26),
]
#: The residual policy's mean abs error on the paper's 290-pour grid (flow liquid), mm, as the
#: README's and docs/results.md's tables report it (``docs/results/flow_ppo-residual/pours.csv``).
SHIPPED_GRID_MM = 0.52


@pytest.mark.skipif(
    not __import__("agents.loader").loader.SHIPPED_RESIDUAL.exists(),
    reason="no residual policy in agents/ppo_residual/",
)
def test_residual_policy_loads_and_pours_to_target():
    """On six fixed pours (every liquid, both bottles, three cups) the shipped policy is within
    2x of its reported accuracy and better than its base controller alone on the same pours
    (2.69 mm against 2.75 when measured): weights that do not correct the base fail."""
    from stable_baselines3 import PPO

    from agents.loader import SHIPPED_RESIDUAL

    model = PPO.load(SHIPPED_RESIDUAL, device="cpu")  # a plain SB3 zip
    # A residual policy: the env's 9 observations and its base's action in; the offset of the
    # base's target out (scale 0: the wrist command is the base's).
    assert model.observation_space.shape == (10,) and model.action_space.shape == (1,)
    # The zip names its checkpoint as the run's record of it does.
    best = (REPO / "docs" / "results" / "ppo_offset_rate" / "best_model.txt").read_text()
    assert best.startswith(f"checkpoint {model.num_timesteps}:"), (model.num_timesteps, best)
    agent = load_agent("ppo-residual")
    assert agent.base_spec == "p-controller-rate:kh=0.3,kv=0.02,search_speed=0.08"
    assert agent.scale == 0.0 and agent.target_offset_mm == 3.0
    assert agent.predict(np.zeros(9, np.float32))[0].shape == (1,)  # the env's action
    errors, base_errors = [], []
    for spec in SHIPPED_TASKS:
        row = run_pour(spec, "ppo-residual", "flow")
        assert row["terminated"] and row["spill_ml"] == 0.0, row
        errors.append(row["abs_error_mm"])
        base_errors.append(run_pour(spec, agent.base_spec, "flow")["abs_error_mm"])
    assert np.mean(errors) <= 2.0 * SHIPPED_GRID_MM, errors
    assert np.mean(errors) < np.mean(base_errors), (errors, base_errors)


def _run_mean_abs_mm(run: str) -> float:
    """A committed run's mean abs error, mm, from its ``pours.csv`` (what the tables report)."""
    import csv

    with open(REPO / "docs" / "results" / run / "pours.csv", newline="") as fh:
        return float(np.mean([float(r["abs_error_mm"]) for r in csv.DictReader(fh)]))


#: Each shipped end-to-end policy: its run's record (the checkpoint it is), the reported run
#: its six-task check is held to, and the physics of that run.
END_TO_END = {
    "ppo": ("ppo_ft", "test_flow_ppo_heldout", "heldout"),
    "dagger": ("ppo_distill", "test_flow_dagger", None),
}


@pytest.mark.parametrize("name", sorted(END_TO_END))
def test_shipped_policy_is_end_to_end_and_pours_to_target(name):
    """``--agent ppo`` and ``--agent dagger`` are plain PPO-format policies on the last
    observations acting on the wrist, no controller and no privileged entry in them; each zip
    is the checkpoint its run's record names, with the PPO updates its name claims (``ppo``:
    PPO's own, kept through the export, the zip's SHA-1 in the record; ``dagger``: none). On
    six fixed held-out tasks (the first of ``EVAL_TASKS``: every liquid, both bottles, all
    cups) its mean abs error is within 2x of the run it is reported with: ``ppo``'s under the
    held-out randomised physics (``docs/results/test_flow_ppo_heldout``), ``dagger``'s nominal."""
    import hashlib

    from stable_baselines3 import PPO
    from stable_baselines3.common.policies import ActorCriticPolicy

    from agents.loader import SHIPPED, SB3Agent
    from agents.memory import HistoryAgent
    from agents.training.tasks import EVAL_TASKS
    from pour_gym.randomize import load_ranges

    record_dir, reported, physics = END_TO_END[name]
    agent = load_agent(name)
    assert isinstance(agent, HistoryAgent) and type(agent.agent) is SB3Agent
    model = agent.agent.model
    assert type(model) is PPO and type(model.policy) is ActorCriticPolicy
    assert model.observation_space.shape == (agent.frames * 9,)
    assert model.action_space.shape == (1,)  # the wrist velocity itself
    record = REPO / "docs" / "results" / record_dir
    saved = PPO.load(SHIPPED[name], device="cpu")
    best = (record / "best_model.txt").read_text()
    assert best.startswith(f"checkpoint {saved.num_timesteps}:"), (saved.num_timesteps, best)
    if name == "ppo":
        shipped = yaml.safe_load((record / "shipped.yml").read_text())
        assert shipped["sha1"] == hashlib.sha1(SHIPPED[name].read_bytes()).hexdigest()
        assert shipped["n_updates"] == saved._n_updates > 0
    else:
        assert saved._n_updates == 0  # distilled: no PPO update ran on it
    env_kwargs = None if physics is None else {"randomize": load_ranges(physics, "flow")}
    errors = []
    for liquid, bottle, cup, vol, tgt, pre, seed in EVAL_TASKS[:6]:
        spec = PourSpec("t", liquid, liquid, bottle, cup, vol, tgt, pre, seed)
        row = run_pour(spec, name, "flow", env_kwargs)
        assert row["terminated"], row
        errors.append(row["abs_error_mm"])
    assert np.mean(errors) <= 2.0 * _run_mean_abs_mm(reported), errors


def test_numpy_actor_is_the_models_deterministic_action():
    agent = load_agent("ppo-residual").policy  # the residual policy itself
    assert agent._actor is not None
    n_obs = agent.model.observation_space.shape[0]
    obs = np.random.default_rng(0).normal(0.0, 20.0, (200, n_obs)).astype(np.float32)
    fast = np.array([agent.predict(o)[0] for o in obs])
    batch = agent.predict(obs)[0]
    norm = agent.vecnormalize.normalize_obs(obs)
    ref = agent.model.predict(norm, deterministic=True)[0]
    assert fast.shape == ref.shape == batch.shape == (200, 1)
    np.testing.assert_allclose(fast, ref, atol=1e-5)
    np.testing.assert_allclose(batch, ref, atol=1e-5)
    assert np.ptp(ref) > 0.1  # the actions vary: a real comparison


def test_latency_choice_is_the_smallest_within_one_standard_error():
    from pour_gym.commands.tune import _choose

    def row(lat, mm, se):
        return {"sensing_latency_s": lat, "opaque_signed_mm": mm, "opaque_signed_se_mm": se}

    rows = [row(0.0, 1.2, 0.3), row(0.2, 1.75, 0.3), row(0.4, 2.05, 0.3), row(0.6, 2.9, 0.3)]
    assert _choose(rows)["sensing_latency_s"] == 0.2  # 0.4 is closer, 0.2 is within 1 se
    tight = [row(0.0, 1.2, 0.05), row(0.2, 1.75, 0.05), row(0.4, 2.3, 0.05)]
    assert _choose(tight)["sensing_latency_s"] == 0.2  # none within: the closest (0.25 mm off)


def test_tuning_ranks_slow_gains_after_the_ones_within_the_pour_time(monkeypatch):
    """Gains whose tuning pours crawl past MAX_MEAN_POUR_S lose to any that finish in time."""
    from pour_gym.commands import tune

    def fake_job(args):
        agent, gains, spec, liquid_model, env_kwargs = args
        slow = gains["kp"] < 0.001  # the slow gains are the more accurate ones
        row = {"abs_error_mm": 0.5 if slow else 2.0, "spill_ml": 0.0, "error_mm": 1.0}
        return gains, spec, {**row, "duration_s": 45.0 if slow else 20.0}

    class Pool:
        def __init__(self, n):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *a):
            return False

        def imap_unordered(self, fn, jobs):
            return map(fake_job, jobs)

    monkeypatch.setattr(tune.mp, "get_context", lambda _: type("C", (), {"Pool": Pool}))
    ranked, signed, mean_time = tune._tune("p-controller", {"kp": [0.0005, 0.002]}, 1, "flow")
    best = dict(ranked[0][0])
    assert best == {"kp": 0.002} and mean_time[ranked[0][0]] == 20.0
    assert signed[(ranked[0][0], "opaque", "se")] == 0.0


def test_a_run_folder_loads_its_chosen_checkpoint_not_its_last_model(tmp_path):
    """``ppo:RUN`` on a folder with both ``best_model.zip`` (the chosen round) and
    ``model.zip`` (the last one) loads the chosen one, with its own statistics."""
    import shutil

    from agents.loader import SHIPPED, agent_files
    from agents.memory import HistoryAgent
    from agents.residual import ResidualAgent

    e2e, residual = SHIPPED["ppo"], SHIPPED["ppo-residual"]
    shutil.copyfile(e2e, tmp_path / "best_model.zip")
    shutil.copyfile(e2e.with_suffix(".vecnormalize.pkl"), tmp_path / "best_model.vecnormalize.pkl")
    shutil.copyfile(residual, tmp_path / "model.zip")
    shutil.copyfile(residual.with_suffix(".residual.json"), tmp_path / "residual.json")
    agent = load_agent(f"ppo:{tmp_path}")
    assert isinstance(agent, HistoryAgent) and not isinstance(agent, ResidualAgent)
    names = [f.name for f in agent_files(f"ppo:{tmp_path}")]
    assert names[:2] == ["best_model.zip", "best_model.vecnormalize.pkl"]
