"""The end-to-end policy's parts: the observation history, the privileged teacher, and
``pour-gym distill`` (a tiny run writes its folder, resumes, and its policy loads as an agent)."""

import csv
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import FlattenObservation, FrameStackObservation

import pour_gym  # noqa: F401
from agents.loader import load_agent
from agents.memory import HistoryAgent, ObsHistory, frames_of
from agents.teacher import PrivilegedTeacher
from agents.training.distill import DistillConfig, distill
from agents.training.tasks import EVAL_TASKS
from pour_gym.commands.cli import main


def test_history_is_gymnasiums_frame_stack_flattened():
    """Training in gymnasium's wrapper and acting through ObsHistory give the policy the same
    input, step for step, across an episode's start."""
    stacked = FlattenObservation(FrameStackObservation(gym.make("Pour-v1", liquid_model="flow"), 4))
    plain = gym.make("Pour-v1", liquid_model="flow")
    hist = ObsHistory(4)
    rng = np.random.default_rng(0)
    for episode in range(2):
        a, _ = stacked.reset(seed=episode)
        b = hist.reset(plain.reset(seed=episode)[0])
        np.testing.assert_array_equal(a, b)
        for _ in range(15):
            act = rng.uniform(-0.2, 1.0, 1).astype(np.float32)
            a = stacked.step(act)[0]
            b = hist.push(plain.step(act)[0])
            np.testing.assert_array_equal(a, b)
    assert frames_of(36) == 4 and frames_of(9) is None and frames_of(10) is None


class _Newest:
    """An agent whose action is its input's newest observation's first entry."""

    def predict(self, x, deterministic=True):
        return np.asarray(x)[:, -9:-8], None


def test_history_agent_restarts_where_an_episode_starts():
    agent = HistoryAgent(_Newest(), 3)
    obs = np.arange(18, dtype=np.float32).reshape(2, 9)
    act, state = agent.predict(obs)  # two envs, fresh histories
    assert act.tolist() == [[0.0], [9.0]]
    act, state = agent.predict(obs + 100, state=state, episode_start=np.array([False, True]))
    assert act.tolist() == [[100.0], [109.0]]
    # env 1 restarted: its history is that one observation three times.
    assert state[1].get().tolist() == np.tile(obs[1] + 100, 3).tolist()
    assert state[0].get()[:9].tolist() == obs[0].tolist()


@pytest.mark.parametrize("task", [EVAL_TASKS[16], EVAL_TASKS[25]], ids=["water25", "prefilled"])
def test_privileged_teacher_pours_where_the_camera_is_blind(task):
    """The teacher (true volumes, no camera) pours to the target within 1 mm, quickly, on the
    held-out pours the camera-fed cascades miss by 9-15 mm (shallow water in the text cup)."""
    liquid, bottle, cup, vol, tgt, pre, seed = task
    env = gym.make("Pour-v1", liquid_model="flow")
    _, info = env.reset(
        seed=seed,
        options=dict(
            liquid=liquid,
            bottle=bottle,
            cup=cup,
            initial_volume_ml=vol,
            target_height_mm=tgt,
            initial_cup_height_mm=pre,
        ),
    )
    teacher = PrivilegedTeacher()
    teacher.reset(env.unwrapped.world.cup, env.unwrapped.world.control_dt)
    done, steps = False, 0
    while not done:
        _, _, term, trunc, info = env.step(np.array([teacher.act(info)], np.float32))
        done, steps = term or trunc, steps + 1
    assert term and info["is_success"], info
    assert abs(info["true_height_mm"] - tgt) < 1.0
    assert steps < 200  # under 20 s


def test_distill_writes_its_run_resumes_and_loads_as_an_agent(tmp_path):
    cfg = DistillConfig(frames=3, rounds=0, episodes=2, dagger_episodes=1, epochs=2, eval_tasks=1)
    distill(cfg, tmp_path)
    with pytest.raises(FileExistsError):
        distill(cfg, tmp_path)
    with pytest.raises(ValueError, match=r"was run with epochs=2 \(asked: epochs=3\)"):
        distill(replace(cfg, rounds=1, epochs=3), tmp_path, resume=True)
    with pytest.raises(ValueError, match="was run with frames=3, episodes=2"):
        distill(DistillConfig(rounds=1), tmp_path, resume=True)
    distill(replace(cfg, rounds=1), tmp_path, resume=True)  # the run's settings, one more round
    with open(tmp_path / "progress.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and int(rows[1]["timesteps"]) > int(rows[0]["timesteps"]) > 0
    for name in ("best_model.zip", "best_model.vecnormalize.pkl", "learning_curve.png"):
        assert (tmp_path / name).is_file(), name
    assert len((tmp_path / "command.txt").read_text().splitlines()) == 2
    agent = load_agent(f"ppo:{tmp_path / 'best_model.zip'}")
    assert isinstance(agent, HistoryAgent) and agent.frames == 3
    action, state = agent.predict(np.zeros(9, np.float32))
    assert action.shape == (1,) and len(state) == 1


def test_distill_bad_settings_are_one_line_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main(["distill", "--frames", "0", "--out", str(tmp_path)])
    assert err.value.code == 2
    assert "frames must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit) as err:
        main(["distill", "--teacher", "kh=fast", "--out", str(tmp_path)])
    assert err.value.code == 2
    assert "teacher option kh must be a number, got 'fast'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="valid: kh"):
        DistillConfig(teacher={"gain": 1.0}).validate()
    with pytest.raises(FileNotFoundError):
        distill(DistillConfig(), tmp_path / "none", resume=True)


def test_distill_resume_keeps_the_runs_settings_on_the_command_line(tmp_path, capsys):
    """``--resume`` without ``--rounds`` runs the rounds the run was started with (not the
    default 8), a changed setting is refused in one line, and a ``pour-gym train`` folder is
    named as another command's run, exit 2 each."""
    import yaml

    def cli(argv):  # the exit code, whether main returns it or exits with it
        try:
            return main(argv)
        except SystemExit as err:
            return err.code

    out = tmp_path / "d"
    small = ["--frames", "3", "--episodes", "2", "--dagger-episodes", "1", "--epochs", "1"]
    assert cli(["distill", *small, "--rounds", "0", "--eval-tasks", "1", "--out", str(out)]) == 0
    assert cli(["distill", "--resume", "--out", str(out)]) == 0
    rows = (out / "progress.csv").read_text().splitlines()
    assert len(rows) == 2  # header and round 0: nothing more was run
    assert yaml.safe_load((out / "config.yml").read_text())["distill"]["rounds"] == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as err:
        main(["distill", "--resume", "--frames", "5", "--out", str(out)])
    assert err.value.code == 2
    msg = capsys.readouterr().err.strip()
    assert "was run with frames=3" in msg and len(msg.splitlines()) == 1
    train = tmp_path / "t"
    (train / "checkpoints").mkdir(parents=True)
    (train / "checkpoints" / "latest.json").write_text("{}")
    (train / "config.yml").write_text(yaml.safe_dump({"algo": "ppo", "hyperparameters": {}}))
    with pytest.raises(SystemExit) as err:
        main(["distill", "--resume", "--out", str(train)])
    assert err.value.code == 2
    msg = capsys.readouterr().err.strip()
    assert "holds another command's run" in msg and len(msg.splitlines()) == 1


def test_dagger_labels_are_the_teachers_while_the_student_acts():
    """A DAgger episode: the env follows the student's actions (its trajectory is the one the
    student's actions replay), and every label is the teacher's action in that state."""
    from agents.training.distill import _Episodes

    cfg = DistillConfig(frames=3, teacher={})

    def student(x):  # tilt to 1.5 rad, then back: not the teacher's pour
        return 0.6 if x[-9 + 4] < 1.5 else -1.0

    got = _Episodes(cfg).run(seed=5, student=student)
    env = gym.make("Pour-v1", liquid_model="flow", initial_cup_height_mm=None)
    obs, info = env.reset(seed=5)
    world = env.unwrapped.world
    teacher = PrivilegedTeacher()
    teacher.reset(world.cup, world.control_dt)
    hist = ObsHistory(3)
    x = hist.reset(obs)
    labels, acts = [], []
    for k in range(len(got["obs"])):
        np.testing.assert_array_equal(got["obs"][k], x.astype(np.float32))
        labels.append(teacher.act(info))
        acts.append(student(x))
        obs, _, term, trunc, info = env.step(np.array([acts[-1]], np.float32))
        x = hist.push(obs)
    env.close()
    assert term or trunc  # the recorded episode is the student's, to its end
    np.testing.assert_allclose(got["actions"][:, 0], labels, rtol=0, atol=1e-6)
    assert not np.allclose(labels, acts)  # the teacher would have acted otherwise
