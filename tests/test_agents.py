"""The agents: the P-controller baseline and the agent loader."""

import numpy as np
import pytest

from agents.loader import load_agent
from agents.p_controller import PController
from pour_gym.commands.evaluate import PourSpec, run_pour


def _obs(est=0.0, rate=0.0, target=40.0, angle=0.5, valid=1.0, age=0.0):
    return np.array([est, rate, target, target - est, angle, 0.0, valid, age, 0.0], np.float32)


@pytest.mark.parametrize("pc", [PController(), PController.anticipating()],
                         ids=["paper", "lead"])  # fmt: skip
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


# Opaque and transparent, two cups. (In the narrow text cup the tuned controller stops early:
# -4 to -6 mm in the pours measured; see the README's results.)
CASES = [
    PourSpec("t", "milk/blue", "milk", "small_opening", "blue", 300.0, 40.0, 0.0, 7),
    PourSpec("t", "water/blue", "water", "small_opening", "blue", 350.0, 30.0, 0.0, 8),
    PourSpec("t", "milk/patterned", "milk", "small_opening", "patterned", 350.0, 40.0, 0.0, 9),
    PourSpec("t", "water/patterned", "water", "small_opening", "patterned", 400.0, 50.0, 0.0, 10),
]


@pytest.fixture(scope="module")
def baseline_rows():
    return [run_pour(c) for c in CASES]


def test_p_controller_pours_to_target(baseline_rows):
    for row in baseline_rows:
        assert row["terminated"], row
        assert row["abs_error_mm"] <= 5.0, row
        assert row["spill_ml"] == 0.0, row


def test_agent_specs_and_bad_ones(tmp_path):
    assert isinstance(load_agent("p-controller"), PController)
    assert load_agent("p-controller:kh=0.9").kh == 0.9
    with pytest.raises(ValueError, match="bad p-controller option 'foo=1'; valid: key=value"):
        load_agent("p-controller:foo=1")
    with pytest.raises(ValueError, match="must be a number"):
        load_agent("p-controller:kh=fast")
    with pytest.raises(ValueError, match="unknown agent 'pid'; valid: p-controller"):
        load_agent("pid")
    with pytest.raises(FileNotFoundError, match="not found"):
        load_agent(f"ppo:{tmp_path / 'missing.zip'}")
    junk = tmp_path / "junk.zip"
    junk.write_text("not a model")
    with pytest.raises(ValueError, match="is not a stable-baselines3 PPO zip"):
        load_agent(f"ppo:{junk}")


def test_only_the_lead_controller_anticipates():
    paper, lead = PController(), PController.anticipating()
    near = _obs(est=38.5, rate=10.0)  # 1.5 mm to go, rising 10 mm/s
    assert paper.predict(near)[0][0] != -1.0  # the paper's pours on until it sees the target
    assert lead.predict(near)[0][0] == -1.0  # ours stops early by 1 mm + 0.3 s x rate
