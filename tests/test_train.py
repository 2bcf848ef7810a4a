"""Training: pour-gym train writes a usable run, resumes, is seeded; rl-zoo3 reads our config."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.training import EVAL_TASKS, algo_kwargs, load_config, train

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "configs" / "ppo.yml"
#: Stage 2's config (the plain critic): what the tests of the residual machinery train.
OFFSET = REPO / "configs" / "ppo_offset.yml"
# One evaluation task keeps the tiny runs quick.
ONE_TASK = EVAL_TASKS[:1]


def _small_config(tmp_path, plain: bool = False, source: Path = OFFSET) -> Path:
    """The repo's config (or ``source``) with tiny rollouts; ``plain`` drops its residual
    ``env_wrapper`` and gSDE (a plain policy with one action noise, as the pretraining sets
    it)."""
    cfg = yaml.safe_load(source.read_text())
    cfg["Pour-v1"].update({"n_steps": 256, "batch_size": 64, "n_epochs": 2})
    if plain:
        for key in ("env_wrapper", "use_sde", "sde_sample_freq"):
            cfg["Pour-v1"].pop(key, None)
    path = tmp_path / "ppo.yml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_config_is_zoo_format_and_parses():
    cfg = load_config(CONFIG)
    assert cfg["env_kwargs"]["liquid_model"] == "flow"
    kw = algo_kwargs(cfg)
    assert "n_envs" not in kw and "normalize" not in kw
    assert kw["policy_kwargs"]["net_arch"] == [128, 128]
    from agents.training import policy_of
    from agents.training.asymmetric import AsymmetricPolicy

    assert policy_of(cfg) is AsymmetricPolicy and policy_of(load_config(OFFSET)) == "MlpPolicy"
    with pytest.raises(ValueError, match="no such class"):
        policy_of({"policy": "agents.training.asymmetric.NoSuchPolicy"})


def test_eval_tasks_are_valid_and_off_the_grid():
    from agents.training import heldout_tasks
    from pour_gym.commands.tune import CONDITIONS
    from pour_gym.task import PAPER_TARGETS_MM, PAPER_VOLUMES_ML, Task

    tuning = {
        (c.liquid, c.bottle, c.cup, c.initial_volume_ml, c.target_height_mm) for c in CONDITIONS
    }
    many = heldout_tasks(96)
    assert many[: len(EVAL_TASKS)] == EVAL_TASKS and heldout_tasks(5) == EVAL_TASKS[:5]
    assert heldout_tasks(96) == many  # a fixed draw
    for liquid, bottle, cup, vol, tgt, pre, _ in many:
        Task(liquid, bottle, cup, vol, tgt, pre).validate()
        assert vol not in PAPER_VOLUMES_ML or tgt not in PAPER_TARGETS_MM
        assert (liquid, bottle, cup, vol, tgt) not in tuning
    for tasks in (EVAL_TASKS, many):
        assert len({t[:6] for t in tasks}) == len(tasks) >= 16
        assert sum(t[5] > 0 for t in tasks) >= len(tasks) / 8  # pre-filled cups too
    assert len({t[0] for t in many[len(EVAL_TASKS) :]}) == 5  # every liquid among the drawn
    with pytest.raises(ValueError, match=r"--eval-tasks must be in \[1, 1000\]"):
        heldout_tasks(0)


def test_train_writes_a_run_resumes_and_is_seeded(tmp_path):
    from stable_baselines3 import PPO

    cfg = _small_config(tmp_path)
    out = tmp_path / "run"
    train(cfg, out, timesteps=256, workers=1, seed=3, eval_tasks=ONE_TASK)
    for f in (
        "model.zip",
        "vecnormalize.pkl",
        "config.yml",
        "command.txt",
        "progress.csv",
        "learning_curve.png",
        "checkpoints/latest.json",
        "best_model.zip",
        "best_model.vecnormalize.pkl",
    ):
        assert (out / f).stat().st_size > 0, f
    rows = (out / "progress.csv").read_text().splitlines()
    assert rows[0].startswith("timesteps,wall_s,eval_mean_abs_error_mm,eval_spill_ml")
    model = PPO.load(out / "model.zip", device="cpu")
    n_obs = model.observation_space.shape[0]
    action, _ = model.predict(np.zeros(n_obs, np.float32), deterministic=True)
    # The residual policy's own actions: the correction and the target offset.
    assert action.shape == model.action_space.shape == (2,)
    from agents.loader import load_agent

    # As users replay it: on the env's observation (9 entries).
    action, _ = load_agent(f"ppo:{out}").predict(np.zeros(9, np.float32))
    assert action.shape == (1,)
    # Same seed, same steps: identical parameters.
    out2 = tmp_path / "run2"
    train(cfg, out2, timesteps=256, workers=1, seed=3, eval_tasks=ONE_TASK)
    p1 = PPO.load(out / "model.zip", device="cpu").policy.state_dict()
    p2 = PPO.load(out2 / "model.zip", device="cpu").policy.state_dict()
    assert all(np.array_equal(p1[k].numpy(), p2[k].numpy()) for k in p1)
    # Resume continues from the checkpoint's timestep count.
    resumed = train(cfg, out, timesteps=512, workers=1, seed=3, resume=True, eval_tasks=ONE_TASK)
    assert resumed.num_timesteps == 512
    rows = (out / "progress.csv").read_text().splitlines()[1:]
    # Row 0 is the untrained residual policy (its base controller), then one per run.
    assert [int(r.split(",")[0]) for r in rows] == [0, 256, 512]


def test_train_tensorboard_writes_event_files(tmp_path):
    """``--tensorboard`` (the ``[tensorboard]`` extra) logs the run's scalars to
    ``OUT/tensorboard``."""
    pytest.importorskip("tensorboard")
    out = tmp_path / "tb"
    train(
        _small_config(tmp_path),
        out,
        timesteps=768,  # three rollouts: the first two updates' scalars are written
        workers=1,
        seed=3,
        eval_tasks=ONE_TASK,
        tensorboard=True,
    )
    events = list((out / "tensorboard").rglob("events.out.tfevents.*"))
    assert events
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for e in events:
        acc = EventAccumulator(str(e))
        acc.Reload()
        tags |= {tag for tag in acc.Tags()["scalars"] if acc.Scalars(tag)}
    # SB3's own scalars, with values: the rollout's and the update's.
    assert "time/fps" in tags and any(t.startswith("train/") for t in tags), tags


def test_train_init_starts_from_a_policy(tmp_path):
    """``--init`` starts a new run from a policy's weights and statistics: its row 0 is that
    policy's held-out score, and the run moves on from there."""
    from agents.loader import SHIPPED_RESIDUAL, load_agent
    from agents.training import evaluate_policy_on_tasks

    # The shipped policy's own config (its base, scale and offset), with a plain critic.
    plain = yaml.safe_load(_small_config(tmp_path, source=CONFIG).read_text())
    entry = plain["Pour-v1"]
    entry["policy"] = "MlpPolicy"
    entry["policy_kwargs"] = "dict(net_arch=[128, 128], log_std_init=-3.0)"
    entry["env_wrapper"][0]["agents.residual.ResidualAction"].pop("privileged")
    cfg = tmp_path / "shipped_plain.yml"
    cfg.write_text(yaml.safe_dump(plain))
    shipped = load_agent("ppo-residual")
    residual = json.loads(Path(SHIPPED_RESIDUAL).with_suffix(".residual.json").read_text())
    pol = shipped.policy
    ref = evaluate_policy_on_tasks(
        pol.model, pol.vecnormalize, "flow", tasks=ONE_TASK, residual=residual
    )
    out = tmp_path / "ft"
    model = train(
        cfg, out, timesteps=256, workers=1, seed=3, eval_tasks=ONE_TASK, init=SHIPPED_RESIDUAL
    )
    first = (out / "progress.csv").read_text().splitlines()[1].split(",")
    assert first[0] == "0"
    assert float(first[2]) == pytest.approx(ref["eval_mean_abs_error_mm"], abs=1e-9)
    moved = model.policy.state_dict()
    start = pol.model.policy.state_dict()
    assert any(not np.array_equal(moved[k].numpy(), start[k].numpy()) for k in start)
    with pytest.raises(ValueError, match="not with --pretrain"):
        train(cfg, tmp_path / "x", timesteps=256, init=SHIPPED_RESIDUAL, pretrain="p-controller")
    with pytest.raises(FileNotFoundError):
        train(cfg, tmp_path / "y", timesteps=256, init=tmp_path / "missing.zip")


def test_train_init_grows_a_policy_by_a_target_offset(tmp_path):
    """``--init`` from a 1-action residual policy (stage 1, ``configs/ppo_velocity.yml``) into
    a config with a target offset (2 actions, ``configs/ppo_offset.yml``): with the actor frozen
    (critic warm-up) the first action is the start's (to float32 rounding of a 2-row product)
    and the new one starts near zero; a policy of other observations, or of other actions, is
    refused."""
    import torch
    from stable_baselines3 import PPO

    (tmp_path / "one").mkdir()
    one_cfg = _small_config(tmp_path / "one", source=REPO / "configs" / "ppo_velocity.yml")
    train(one_cfg, tmp_path / "stage1", timesteps=256, workers=1, seed=3, eval_tasks=ONE_TASK)
    cfg_path = _small_config(tmp_path)
    cfg = yaml.safe_load(cfg_path.read_text())
    wrapper = cfg["Pour-v1"]["env_wrapper"][0]["agents.residual.ResidualAction"]
    wrapper["target_offset_mm"] = 3.0
    cfg_path.write_text(yaml.safe_dump(cfg))
    model = train(
        cfg_path,
        tmp_path / "grown",
        timesteps=256,
        workers=1,
        seed=3,
        eval_tasks=ONE_TASK,
        init=tmp_path / "stage1" / "model.zip",
        critic_warmup=1024,
    )
    start = PPO.load(tmp_path / "stage1" / "model.zip", device="cpu")
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(64, 10)), dtype=torch.float32)
    with torch.no_grad():
        new = model.policy.get_distribution(obs).distribution.mean.numpy()
        old = start.policy.get_distribution(obs).distribution.mean.numpy()
    assert new.shape == (64, 2) and old.shape == (64, 1)
    np.testing.assert_allclose(new[:, 0], old[:, 0], rtol=0, atol=1e-6)
    assert np.abs(new[:, 1]).max() < 0.1 and np.abs(old[:, 0]).max() > 1e-4
    (tmp_path / "p").mkdir()
    plain = _small_config(tmp_path / "p", plain=True)
    with pytest.raises(ValueError, match="observations of shape"):
        train(plain, tmp_path / "bad", timesteps=256, init=tmp_path / "stage1" / "model.zip")
    # An offset-only config (scale 0) has one action too, but not the start's correction.
    wrapper["scale"] = 0.0
    cfg_path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=r"its actions \(correction\) are not the first"):
        train(cfg_path, tmp_path / "bad2", timesteps=256, init=tmp_path / "stage1" / "model.zip")
    assert not (tmp_path / "bad2").exists()


def test_critic_warmup_trains_only_the_value_function(tmp_path):
    """During ``--critic-warmup`` the policy's action distribution stays as it was built (one
    rollout or two of warm-up leave it the same, and the same seed without warm-up moves it)
    while the value function learns."""
    from agents.training import actor_parameters

    cfg = _small_config(tmp_path)

    def run(name, steps, warmup):
        model = train(
            cfg,
            tmp_path / name,
            timesteps=steps,
            workers=1,
            seed=2,
            eval_tasks=ONE_TASK,
            critic_warmup=warmup,
        )
        frozen = {id(p) for p in actor_parameters(model.policy)}
        named = model.policy.named_parameters()
        actor = {k for k, p in named if id(p) in frozen}
        return {k: v.numpy().copy() for k, v in model.policy.state_dict().items()}, actor

    one, actor = run("one", 256, 1024)
    two, _ = run("two", 512, 1024)
    plain, _ = run("plain", 512, 0)
    assert {k.split(".")[0] for k in actor} >= {"action_net", "log_std", "mlp_extractor"}
    assert not any(k.startswith("value_net") for k in actor)
    for k in actor:
        np.testing.assert_array_equal(one[k], two[k])
    assert any(not np.array_equal(two[k], plain[k]) for k in actor)
    assert any(not np.array_equal(one[k], two[k]) for k in one if k.startswith("value_net"))
    with pytest.raises(ValueError, match="--critic-warmup must be >= 0"):
        train(cfg, tmp_path / "bad", timesteps=256, critic_warmup=-1)


def test_best_checkpoint_is_lowest_error_within_one_pour_of_the_best_success(tmp_path):
    from agents.training import best_checkpoint

    assert best_checkpoint(tmp_path) is None
    (tmp_path / "progress.csv").write_text(
        "timesteps,wall_s,eval_mean_abs_error_mm,eval_spill_ml,eval_success_rate\n"
        "0,1,0.1,0,1.0\n100,2,0.9,0,0.9\n200,3,1.5,0,1.0\n300,4,1.2,0,1.0\n400,5,0.5,0,0.8\n"
    )
    assert best_checkpoint(tmp_path) == 300  # the start's row (0) has no checkpoint
    # Ten held-out tasks: 0.9 is one pour below the best, and its error is the lowest.
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"eval_tasks": [[0]] * 10}))
    assert best_checkpoint(tmp_path) == 100
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"eval_tasks": [[0]] * 20}))
    assert best_checkpoint(tmp_path) == 300  # 0.9 is two pours below
    # A critic warm-up to 100 steps: its checkpoints (the start's policy) are not chosen.
    warm = {"eval_tasks": [[0]] * 10, "args": {"critic_warmup": 100}}
    (tmp_path / "config.yml").write_text(yaml.safe_dump(warm))
    assert best_checkpoint(tmp_path) == 300
    warm["args"]["critic_warmup"] = 400
    (tmp_path / "config.yml").write_text(yaml.safe_dump(warm))
    assert best_checkpoint(tmp_path) is None  # nothing past the warm-up yet


def test_labelling_teacher_reads_its_stop_from_the_observation():
    from agents.p_controller import PController
    from agents.training.pretrain import LATCH_SPEED, ObservedLatch
    from pour_gym.env import OBS_INDEX

    o = np.zeros((2, len(OBS_INDEX)))
    o[:, OBS_INDEX["estimated_height"]] = 20.0
    o[:, OBS_INDEX["remaining_height"]] = 5.0  # below target, a fresh height: tilt on
    o[:, OBS_INDEX["measurement_valid"]] = 1.0
    o[0, OBS_INDEX["wrist_velocity"]] = -LATCH_SPEED - 0.1  # turning back fast: stopped
    teacher = ObservedLatch(PController())
    a, state = teacher.predict(o)
    assert a[0, 0] == -1.0 and a[1, 0] > 0.0 and state is None
    # The paper's controller, once it has stopped, keeps rotating back; the labeller agrees
    # only where the observation shows it.
    pc = PController()
    _, st = pc.predict(np.where(np.arange(len(OBS_INDEX)) == 3, -1.0, o[1]), None)
    assert pc.predict(o[1], st)[0][0] == -1.0 and teacher.predict(o[1:])[0][0, 0] > 0.0


@pytest.mark.heavy
def test_pretraining_clones_the_teacher(tmp_path):
    from agents.loader import load_agent
    from agents.training import pretrain as bc

    cfg = _small_config(tmp_path, plain=True)
    out = tmp_path / "run"
    model = train(
        cfg,
        out,
        timesteps=256,
        workers=1,
        seed=1,
        eval_tasks=ONE_TASK,
        pretrain="p-controller",
        pretrain_episodes=2,
    )
    used = yaml.safe_load((out / "config.yml").read_text())["pretrain"]
    assert used["teacher"] == "p-controller" and used["episodes"] == 2 + 2 * 1
    # The teacher pours: the paper's controller has 3.8 mm on the flow grid, more for water, and
    # 4 drawn tasks can be hard ones; one that does not pour misses by the target, >= 20 mm.
    assert used["steps"] > 200 and used["teacher_mean_abs_error_mm"] < 15.0
    rows = (out / "progress.csv").read_text().splitlines()
    assert rows[1].startswith("0,") and len(rows) == 3  # the cloned policy's row, then PPO's
    assert model.policy.log_std.item() == pytest.approx(bc.LOG_STD, abs=0.05)
    # Cloning fits the teacher's actions on its states far better than doing nothing.
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.training import make_env

    venv = make_env("flow", 1, 5, {})
    data = bc.collect(load_agent("p-controller"), venv, 2, 0.99, progress=False)
    norm = VecNormalize(venv, norm_reward=False)
    fresh = PPO("MlpPolicy", norm, n_steps=64, batch_size=64, seed=0, device="cpu")
    fit = bc.clone(fresh, data, norm, epochs=100)
    pred = bc.student_of(fresh, norm)(data["obs"])
    venv.close()
    mse = float(np.mean((pred - data["actions"]) ** 2))
    assert mse == pytest.approx(fit["action_mse"], rel=0.5)
    assert mse < 0.25 * float(np.mean(data["actions"] ** 2))
    assert np.allclose(norm.obs_rms.mean, data["obs"].mean(axis=0), atol=1e-4)


def _train_cli(*argv: str) -> subprocess.CompletedProcess:
    """``pour-gym train ARGV`` in a fresh process, its output captured."""
    return subprocess.run(
        [sys.executable, "-m", "pour_gym.commands.cli", "train", *argv],
        capture_output=True,
        text=True,
    )


def test_train_bad_input(tmp_path):
    with pytest.raises(ValueError, match="unknown algo 'dqn'; valid: ppo"):
        train(CONFIG, tmp_path / "a", algo="dqn")
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml.safe_dump({"Pour-v1": {"policy": "MlpPolicy"}}))
    with pytest.raises(ValueError, match="lacks n_timesteps, n_envs"):
        train(bad, tmp_path / "b")
    bad.write_text(yaml.safe_dump({"CartPole-v1": {}}))
    with pytest.raises(ValueError, match="no 'Pour-v1' entry"):
        train(bad, tmp_path / "c")
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "model.zip").write_text("x")
    with pytest.raises(FileExistsError, match="holds another run"):
        train(CONFIG, tmp_path / "d")
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        train(CONFIG, tmp_path / "e", resume=True)
    r = _train_cli("--algo", "dqn", "--out", str(tmp_path / "f"))
    assert r.returncode == 2 and "unknown algo 'dqn'" in r.stderr and "Traceback" not in r.stderr
    # Another algorithm's config: its hyperparameters named, the algorithm's own config shown.
    r = _train_cli("--algo", "sac", "--config", str(CONFIG), "--out", str(tmp_path / "f"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "SAC takes no n_epochs" in r.stderr and "configs/benchmark/sac.yml" in r.stderr
    assert not (tmp_path / "f").exists()
    r = _train_cli("--pretrain", "teacher", "--out", str(tmp_path / "g"))
    assert r.returncode == 2 and "unknown agent 'teacher'" in r.stderr
    assert not (tmp_path / "g").exists()
    r = _train_cli("--eval-tasks", "0")
    assert r.returncode == 2 and "--eval-tasks must be in [1, 1000], got 0" in r.stderr
    with pytest.raises(ValueError, match="--pretrain-episodes must be >= 1"):
        train(CONFIG, tmp_path / "h", pretrain="p-controller", pretrain_episodes=0)


def _zoo_train(conf: Path, tmp_path: Path) -> Path:
    """``rl_zoo3.train`` for 256 steps with ``conf``; its run folder."""
    cmd = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        "--algo",
        "ppo",
        "--env",
        "Pour-v1",
        "--gym-packages",
        "pour_gym",
        "--conf-file",
        str(conf),
        "-n",
        "256",
        "--log-folder",
        str(tmp_path / "logs"),
        "--eval-freq",
        "-1",
        "--seed",
        "0",
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    return next((tmp_path / "logs" / "ppo").glob("Pour-v1_*"))


@pytest.mark.heavy
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl_zoo3 not installed")
def test_rl_zoo3_trains_with_the_repo_config_as_a_plain_policy(tmp_path):
    cfg = yaml.safe_load(CONFIG.read_text())
    cfg["Pour-v1"].update({"n_envs": 1, "n_steps": 128, "batch_size": 64, "n_epochs": 1})
    cfg["Pour-v1"].pop("env_wrapper")  # no wrapper, no privileged entries: a plain policy
    cfg["Pour-v1"]["policy"] = "MlpPolicy"
    cfg["Pour-v1"]["policy_kwargs"] = "dict(net_arch=[128, 128], log_std_init=-3.0)"
    conf = tmp_path / "ppo.yml"
    conf.write_text(yaml.safe_dump(cfg))
    run = _zoo_train(conf, tmp_path)
    assert (run / "Pour-v1.zip").exists() and (run / "Pour-v1" / "vecnormalize.pkl").exists()
    # Our loader takes the zoo's log folder.
    from agents.loader import load_agent

    agent = load_agent(f"ppo:{run}")
    action, _ = agent.predict(np.zeros(9, np.float32))
    assert action.shape == (1,)


@pytest.mark.heavy
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl_zoo3 not installed")
def test_rl_zoo3_trains_a_residual_policy_and_our_loader_replays_it(tmp_path):
    """configs/ppo.yml's env_wrapper is rl-zoo3's; the zoo trains with the file unmodified
    (but for tiny rollouts), and its log folder (the saved config names the wrapper) loads as a
    residual agent."""
    from agents.loader import load_agent
    from agents.residual import ResidualAgent

    cfg = yaml.safe_load(CONFIG.read_text())
    cfg["Pour-v1"].update({"n_envs": 1, "n_steps": 128, "batch_size": 64, "n_epochs": 1})
    conf = tmp_path / "res.yml"
    conf.write_text(yaml.safe_dump(cfg))
    run = _zoo_train(conf, tmp_path)
    agent = load_agent(f"ppo:{run}")
    wrapper = cfg["Pour-v1"]["env_wrapper"][0]["agents.residual.ResidualAction"]
    assert isinstance(agent, ResidualAgent) and agent.scale == wrapper["scale"]
    assert (
        agent.base_spec == wrapper["base"] == "p-controller-rate:kh=0.3,kv=0.02,search_speed=0.08"
    )
    action, _ = agent.predict(np.zeros(9, np.float32))
    assert action.shape == (1,)


@pytest.mark.heavy
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="needs ray (the [ray] extra)")
def test_train_on_ray_writes_the_local_runs_files_and_rolls_out_alike(tmp_path):
    """``pour-gym train --backend ray`` (a local Ray, two actors): the run folder holds what
    the local backend's does, and the same seed gives the same first rollout."""
    from pour_gym.commands.cli import main as cli_main

    cfg = _small_config(tmp_path, plain=True)
    runs = {}
    for backend in ("local", "ray"):
        out = tmp_path / backend
        argv = ["train", "--config", str(cfg), "--timesteps", "512", "--workers", "2"]
        argv += ["--seed", "4", "--out", str(out), "--backend", backend, "--eval-tasks", "1"]
        assert cli_main(argv) == 0
        runs[backend] = out
    files = {b: sorted(p.relative_to(o).as_posix() for p in o.rglob("*") if p.is_file())
             for b, o in runs.items()}  # fmt: skip
    assert files["ray"] == files["local"] and "model.zip" in files["ray"]
    used = yaml.safe_load((runs["ray"] / "config.yml").read_text())
    assert used["args"]["backend"] == "ray" and used["args"]["workers"] == 2

    from agents.training.tasks import make_env

    rollouts, dones = [], []
    script = ([1.0] * 25 + [-1.0] * 35) * 3  # pour, back upright: episodes end and reset
    for backend in ("local", "ray"):
        venv = make_env("flow", 2, 9, {}, None, backend)
        obs, done = [venv.reset()], []
        for a in script:
            o, _, d, infos = venv.step(np.full((2, 1), a, np.float32))
            obs.append(o)
            done.append(d)
            obs += [i["terminal_observation"][None] for i in infos if "terminal_observation" in i]
        venv.close()
        rollouts.append(np.concatenate([np.atleast_2d(o) for o in obs]))
        dones.append(np.array(done))
    assert dones[0].any()  # the auto-reset was crossed
    np.testing.assert_array_equal(dones[0], dones[1])
    np.testing.assert_array_equal(rollouts[0], rollouts[1])


def test_train_rejects_a_bad_backend(tmp_path, capsys):
    from pour_gym.commands.cli import main as cli_main

    with pytest.raises(SystemExit) as ex:
        cli_main(["train", "--backend", "slurm", "--out", str(tmp_path / "x")])
    assert ex.value.code == 2
    assert "valid: local, ray" in capsys.readouterr().err
    with pytest.raises(ValueError, match="--address is for --backend ray"):
        train(_small_config(tmp_path), tmp_path / "y", timesteps=256, address="127.0.0.1:6379")


@pytest.mark.heavy
def test_a_ray_actor_failing_to_build_its_env_shuts_the_local_ray_down():
    """An actor whose env raises in ``__init__``: the error reaches the caller and the local
    Ray the vector env started is shut down (none left running for the next command)."""
    pytest.importorskip("ray")
    import functools

    import gymnasium as gym
    import ray

    from agents.training.ray_vec_env import RayVecEnv

    bad = functools.partial(gym.make, "pour_gym:Pour-v1", liquid_model="sph")
    assert not ray.is_initialized()
    with pytest.raises(Exception, match="unknown liquid_model 'sph'"):
        RayVecEnv([bad, bad])
    assert not ray.is_initialized()


def test_env_layout_runs_many_envs_in_one_process_or_one_per_process():
    """The config's n_envs: one process each when the cores allow, else all in this process;
    --workers 1 puts them all here, --workers above n_envs makes that many, fewer groups the
    envs in that many processes, and fewer than 1 is one clear error."""
    import os

    from agents.training.spec import env_layout

    cores = os.cpu_count() or 1
    assert env_layout(1) == (1, 1)
    assert env_layout(cores + 6) == (cores + 6, 1)  # more envs than cores: one process
    assert env_layout(8, 1) == (8, 1)
    assert env_layout(1, 2) == (2, 2)  # the former --workers: that many envs, one each
    assert env_layout(4, 4) == (4, 4)
    assert env_layout(8, 2) == (8, 2)  # 4 envs in each of 2 processes
    with pytest.raises(ValueError, match="must be >= 1"):
        env_layout(8, 0)


def test_a_linear_schedule_is_read_as_rl_zoo3_writes_it():
    from agents.training.config import parse_value

    lr = parse_value("lin_3e-4")
    assert lr(1.0) == pytest.approx(3e-4) and lr(0.25) == pytest.approx(7.5e-5) and lr(0.0) == 0
    with pytest.raises(ValueError, match="lin_ takes a number"):
        parse_value("lin_fast")


def test_a_policy_trained_with_observation_options_evaluates_in_an_env_made_with_them(
    tmp_path,
):
    """Several envs in one process, the trial config's options: the run's policy loads as
    ``ppo:RUN`` with those options, and ``evaluate``'s pour makes its env with them."""
    from agents.loader import load_agent
    from pour_gym.commands.evaluate.grid import PourSpec
    from pour_gym.commands.evaluate.runner import run_pour

    cfg = _small_config(tmp_path, source=REPO / "configs" / "trials" / "ppo_markov.yml")
    used = yaml.safe_load(cfg.read_text())
    used["Pour-v1"].update({"n_steps": 32, "batch_size": 64})  # 4 envs x 32 a rollout
    used["Pour-v1"]["n_envs"] = 4
    # With the training devices: the run trains in them, its record names them.
    used["Pour-v1"]["env_wrapper"] = [
        {"agents.training.shaping.TiltedStarts": {"decay_steps": 64}},
        "agents.training.shaping.SearchShaping",
    ]
    cfg.write_text(yaml.safe_dump(used))
    out = tmp_path / "run"
    model = train(cfg, out, timesteps=128, workers=1, seed=0, eval_tasks=ONE_TASK)
    assert model.n_envs == 4 and model.observation_space.shape == (18,)
    outer = model.get_env().venv.envs[0]  # the devices around SB3's Monitor (task rewards)
    assert type(outer).__name__ == "SearchShaping" and outer.gamma == 0.995
    assert type(outer.env).__name__ == "TiltedStarts" and outer.env.steps == 32
    saved = yaml.safe_load((out / "config.yml").read_text())
    assert saved["args"]["workers"] == 1 and saved["hyperparams"]["env_wrapper"]
    agent = load_agent(f"ppo:{out}")
    assert agent.env_kwargs == {"obs_action_history": 8, "obs_time_left": True}
    spec = PourSpec("test", "c", "water", "small_opening", "blue", 300.0, 30.0, 0.0, 0)
    row = run_pour(spec, f"ppo:{out}", "flow")
    assert row["steps"] > 0


def test_train_bad_torch_threads_is_one_line_exit_2(tmp_path, capsys):
    from pour_gym.commands.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["train", "--torch-threads", "0", "--out", str(tmp_path / "r")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "--torch-threads must be >= 1" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_a_state_rung_policy_is_evaluated_only_when_the_rung_is_asked_for(tmp_path, capsys):
    from pour_gym.commands.cli import main

    cfg = _small_config(tmp_path, source=REPO / "configs" / "trials" / "ppo_markov.yml")
    used = yaml.safe_load(cfg.read_text())
    used["Pour-v1"].update({"n_steps": 64, "batch_size": 64, "n_envs": 1})
    used["Pour-v1"]["env_kwargs"]["obs_mode"] = "state"
    cfg.write_text(yaml.safe_dump(used))
    run = tmp_path / "run"
    train(cfg, run, timesteps=64, workers=1, seed=0, eval_tasks=ONE_TASK)
    argv = ["evaluate", "--agent", f"ppo:{run}", "--experiment", "bottle_opening",
            "--pours", "1", "--workers", "1", "--liquid-model", "flow"]  # fmt: skip
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out", str(tmp_path / "refused")])
    assert exc.value.code == 2
    assert "pass --state-rung" in capsys.readouterr().err
    assert main([*argv, "--state-rung", "--out", str(tmp_path / "state")]) == 0
    saved = yaml.safe_load((tmp_path / "state" / "config.yml").read_text())
    assert saved["observation_rung"] == "state" and saved["args"]["state_rung"] is True


def test_grouped_envs_in_two_processes_step_as_one_process_does():
    """8 envs in 2 processes (4 each) return what the same envs in this process return, to the
    bit: observations, rewards, ends (the auto-reset included) and infos; the attribute and
    method calls reach the env they name."""
    from agents.training.grouped_vec_env import GroupedSubprocVecEnv
    from agents.training.tasks import make_env

    kw = {"max_episode_steps": 25}  # every episode ends inside the 40 steps
    one = make_env("flow", 4, seed=5, env_kwargs=kw, workers=1)
    two = make_env("flow", 4, seed=5, env_kwargs=kw, workers=2)
    try:
        assert isinstance(two, GroupedSubprocVecEnv) and two.groups == [[0, 1], [2, 3]]
        np.testing.assert_array_equal(one.reset(), two.reset())
        rng = np.random.default_rng(0)
        ended = 0
        for _ in range(40):
            act = rng.uniform(-1.0, 1.0, (4, 1)).astype(np.float32)
            a, b = one.step(act), two.step(act)
            for x, y in zip(a[:3], b[:3], strict=True):
                np.testing.assert_array_equal(x, y)
            for x, y in zip(a[3], b[3], strict=True):
                assert x.keys() == y.keys()
                assert x["true_height_mm"] == y["true_height_mm"]
                if "terminal_observation" in x:
                    np.testing.assert_array_equal(
                        x["terminal_observation"], y["terminal_observation"]
                    )
            ended += int(a[2].sum())
        assert ended == 4
        assert one.get_attr("time_limit_steps") == two.get_attr("time_limit_steps") == [600] * 4
        two.set_attr("time_limit_steps", 300, indices=[2])
        assert two.get_attr("time_limit_steps", indices=[1, 2]) == [600, 300]
        tasks = two.env_method("get_wrapper_attr", "task", indices=[3])
        assert tasks == one.env_method("get_wrapper_attr", "task", indices=[3])
    finally:
        one.close()
        two.close()
