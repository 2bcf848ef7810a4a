"""The standard algorithms on Pour-v1 (``pour-gym train --algo``, rl-zoo3 with the benchmark's
configs unmodified) and ``pour-gym benchmark`` on a tiny budget."""

from __future__ import annotations

import csv
import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from pour_gym.commands.cli import main

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs" / "benchmark"
ALGOS = ("ppo", "sac", "td3", "tqc", "recurrent_ppo")
#: rl-zoo3's names for them.
ZOO_NAMES = {"recurrent_ppo": "ppo_lstm"}
CONTRIB = importlib.util.find_spec("sb3_contrib") is not None


def _needs(algo: str):
    return pytest.mark.skipif(
        algo in ("tqc", "recurrent_ppo") and not CONTRIB, reason="sb3-contrib not installed"
    )


@pytest.mark.heavy
@pytest.mark.parametrize("algo", [pytest.param(a, marks=_needs(a)) for a in ALGOS])
def test_each_algorithm_trains_512_steps_with_pour_gym_train(algo, tmp_path):
    from agents.loader import load_agent
    from agents.training.config import algo_class

    out = tmp_path / algo
    rc = main(
        ["train", "--algo", algo, "--config", str(CONFIGS / f"{algo}.yml"), "--timesteps",
         "512", "--eval-tasks", "1", "--out", str(out)]
    )  # fmt: skip
    assert rc == 0
    used = yaml.safe_load((out / "config.yml").read_text())
    assert used["algo"] == algo and "env_wrapper" not in used["hyperparams"]  # on the wrist
    with open(out / "progress.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert int(rows[-1]["timesteps"]) >= 512 and float(rows[-1]["eval_pour_time_s"]) > 0
    model = algo_class(algo).load(out / "model.zip", device="cpu")
    assert model.num_timesteps >= 512 and model._n_updates > 0  # it learned, not only acted
    agent = load_agent(f"{algo}:{out}")
    assert type(agent.model).__name__ == type(model).__name__
    action, _ = agent.predict(np.zeros(9, np.float32), episode_start=np.array([True]))
    assert np.asarray(action).shape == (1,) and -1 <= float(np.asarray(action)[0]) <= 1


@pytest.mark.heavy
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl_zoo3 not installed")
@pytest.mark.parametrize("algo", [pytest.param(a, marks=_needs(a)) for a in ALGOS])
def test_rl_zoo3_trains_each_benchmark_config_unmodified(algo, tmp_path):
    zoo = ZOO_NAMES.get(algo, algo)
    cmd = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", zoo, "--env", "Pour-v1",
        "--gym-packages", "pour_gym", "--conf-file", str(CONFIGS / f"{algo}.yml"), "-n", "512",
        "--log-folder", str(tmp_path / "logs"), "--eval-freq", "-1", "--seed", "0",
    ]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    run = next((tmp_path / "logs" / zoo).glob("Pour-v1_*"))
    from agents.loader import load_agent

    agent = load_agent(f"{algo}:{run}")  # the zoo's log folder loads as our agent
    assert agent.model.num_timesteps >= 512 and agent.model._n_updates > 0


@pytest.mark.heavy
def test_an_off_policy_run_resumes_with_its_replay_buffer(tmp_path, capsys):
    from agents.training import heldout_tasks, train

    kw = dict(algo="sac", eval_tasks=heldout_tasks(1), progress=False)
    cfg = CONFIGS / "sac.yml"
    train(cfg, tmp_path / "sac", timesteps=512, **kw)
    assert (tmp_path / "sac" / "checkpoints" / "model_512.replay_buffer.pkl").is_file()
    model = train(cfg, tmp_path / "sac", timesteps=768, resume=True, **kw)
    # The checkpoint's 512 transitions and the resumed run's 256: nothing lost.
    assert model.num_timesteps == 768 and model.replay_buffer.size() == 768
    assert [p.name for p in (tmp_path / "sac" / "checkpoints").glob("*.replay_buffer.pkl")] == [
        "model_768.replay_buffer.pkl"
    ]  # the latest only
    with pytest.raises(SystemExit) as exc:
        main(["train", "--resume", "--out", str(tmp_path / "sac"), "--config", str(cfg)])
    assert exc.value.code == 2 and "trained with --algo sac, not ppo" in capsys.readouterr().err


def test_train_rejects_bad_algorithm_arguments(tmp_path, capsys):
    for argv, words in (
        (["--algo", "dqn"], "valid: ppo, sac, td3, tqc, recurrent_ppo"),
        (["--algo", "sac", "--critic-warmup", "100"], "--critic-warmup: for --algo ppo only"),
        (["--algo", "td3", "--init", "agents/ppo/Pour-v1.zip"], "--init: for --algo ppo only"),
        (["--algo", "sac", "--eval-freq", "0"], "--eval-freq must be >= 1"),
        (["--algo", "ppo"], "PPO takes no buffer_size"),  # SAC's config
    ):
        with pytest.raises(SystemExit) as exc:
            main(["train", *argv, "--config", str(CONFIGS / "sac.yml"), "--out", str(tmp_path)])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1, err


def _bench(out: Path, *extra: str) -> int:
    return main(
        ["benchmark", "--algos", "ppo,sac", "--seeds", "2", "--timesteps", "512",
         "--eval-tasks", "1", "--workers", "2", "--out", str(out), *extra]
    )  # fmt: skip


@pytest.mark.heavy
def test_benchmark_on_a_tiny_budget_writes_its_table_and_curves_and_resumes(tmp_path, capsys):
    out = tmp_path / "bench"
    assert _bench(out) == 0
    table = (out / "benchmark.md").read_text()
    for name in ("| ppo | 2 |", "| sac | 2 |", "p-controller (reference)", "learning_curves.png"):
        assert name in table
    assert (out / "learning_curves.png").stat().st_size > 10_000
    # The final policies pooled over seeds and tasks, with intervals, beside the references.
    assert "| mean err mm | median err mm | IQM err mm |" in table
    assert "| p-controller-lead (reference) | - |" in table.split("pooled over seeds")[-1]
    for algo in ("ppo", "sac"):
        for seed in (0, 1):
            rows = (out / algo / f"seed_{seed}" / "final_tasks.csv").read_text().splitlines()
            assert rows[0] == "abs_error_mm,spill_ml,success,pour_time_s" and len(rows) == 2
    # The results page carries a benchmark folder's table.
    from pour_gym.commands.evaluate.page import results_page

    page = results_page(tmp_path, tmp_path / "results.md")
    assert "## Benchmarks" in page and "| sac | 2 |" in page and "bench/learning_curves.png" in page
    with open(out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted((r["algo"], r["seed"]) for r in rows) == [
        ("ppo", "0"), ("ppo", "1"), ("sac", "0"), ("sac", "1")
    ]  # fmt: skip
    # The two seeds are two runs.
    sac = [float(r["eval_mean_abs_error_mm"]) for r in rows if r["algo"] == "sac"]
    assert sac[0] != sac[1]
    # An interrupted benchmark: one run lost its end, the others are kept as they are.
    kept = (out / "ppo" / "seed_0" / "model.zip").stat().st_mtime_ns
    (out / "sac" / "seed_1" / "model.zip").unlink()
    assert _bench(out, "--resume") == 0
    assert (out / "ppo" / "seed_0" / "model.zip").stat().st_mtime_ns == kept
    assert (out / "sac" / "seed_1" / "model.zip").is_file()
    assert "| sac | 2 |" in (out / "benchmark.md").read_text()
    capsys.readouterr()
    # Another budget on resume, no --resume, a bad algorithm: one line each, exit code 2.
    for argv, words in (
        (["--resume", "--timesteps", "1024"], "other timesteps"),
        ([], "pass --resume"),
    ):
        with pytest.raises(SystemExit) as exc:
            main(
                ["benchmark", "--algos", "ppo,sac", "--seeds", "2", "--timesteps", "512",
                 "--eval-tasks", "1", "--out", str(out), *argv]
            )  # fmt: skip
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1, err
    with pytest.raises(SystemExit) as exc:
        main(["benchmark", "--algos", "ppo,a2c", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert "valid: ppo, sac, td3, tqc, recurrent_ppo, all" in capsys.readouterr().err


@pytest.mark.parametrize("algo", ALGOS)
def test_the_state_rung_configs_are_the_benchmarks_on_the_state_rung(algo):
    """configs/benchmark_state/ALGO.yml: the same algorithm and its settings (PPO's the
    state-rung trial's), on the state rung without the camera with the Markov observation; its
    env makes and steps."""
    import gymnasium as gym

    from agents.training.config import load_config

    cfg = load_config(ROOT / "configs" / "benchmark_state" / f"{algo}.yml")
    base = load_config(
        ROOT / "configs" / ("trials/ppo_state.yml" if algo == "ppo" else f"benchmark/{algo}.yml")
    )
    kw = dict(cfg["env_kwargs"])
    assert {k: kw.pop(k) for k in ("obs_mode", "camera", "obs_action_history", "obs_time_left")}
    assert kw == {"liquid_model": "flow", "initial_cup_height_mm": None}
    assert {k: v for k, v in cfg.items() if k != "env_kwargs"} == {
        k: v for k, v in base.items() if k != "env_kwargs"
    }
    env = gym.make("Pour-v1", **cfg["env_kwargs"])
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.sensing is None and obs.shape == (19,)
    env.step(np.array([0.5], np.float32))
    env.close()
