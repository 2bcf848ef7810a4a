"""``pour-gym bench``: speed of the physics (and, as they exist, the sensing and the env)."""

from __future__ import annotations

import time

import numpy as np

from pour_gym.commands.pours import tilt_hold_back
from pour_gym.liquid import replay
from pour_gym.liquid.particles import clear_settle_cache
from pour_gym.sim.world import PourWorld, WorldConfig


def bench_physics(
    volume_ml: float = 400.0,
    angle_deg: float = 100.0,
    hold_s: float = 2.5,
    liquid_model: str = "particles",
) -> dict:
    """A scripted pour of water from the small bottle into the blue cup, timed.

    Tilts to ``angle_deg`` (past the ~82 deg onset of 400 ml), holds, tilts back and settles.

    Returns:
        A dict of the figures printed by ``pour-gym bench``.
    """
    world = PourWorld("water", "small_opening", "blue", WorldConfig(liquid_model=liquid_model))
    clear_settle_cache()
    t0 = time.perf_counter()
    world.reset(volume_ml)
    reset_cold = time.perf_counter() - t0
    for _ in range(3):  # load the compiled kernels outside the timing
        world.step(1.0)
    t0 = time.perf_counter()
    world.reset(volume_ml)
    reset_warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    with replay.CACHE.off():  # the solver's speed: every step solved
        recs = tilt_hold_back(world, np.radians(angle_deg), hold_s)
    wall = time.perf_counter() - t0
    n_steps = len(recs)
    sim = recs[-1].t
    substeps = n_steps * world.config.substeps
    n = world.liquid.n if liquid_model == "particles" else 0
    v = recs[-1].volumes
    world.close()
    return {
        "liquid_model": liquid_model,
        "volume_ml": volume_ml,
        "angle_deg": angle_deg,
        "control_hz": world.config.control_hz,
        "particles": n,
        "control_steps": n_steps,
        "substeps_per_control_step": world.config.substeps,
        "us_per_particle_substep": wall / (substeps * n) * 1e6 if n else float("nan"),
        "ms_per_control_step": wall / n_steps * 1e3,
        "control_steps_per_s": n_steps / wall,
        "realtime_factor": sim / wall,
        "reset_cold_s": reset_cold,
        "reset_cached_s": reset_warm,
        "poured_ml": v.cup_ml,
        "spilled_ml": v.spilled_ml,
    }


#: Run in a fresh process by :func:`bench_threads`: the physics bench's figures as JSON.
_PHYSICS_CHILD = (
    "import json; from pour_gym.commands.bench import bench_physics; "
    "print(json.dumps(bench_physics()))"
)


def bench_threads(threads: int = 2, rounds: int = 2) -> dict:
    """The particle liquid's control steps/s (:func:`bench_physics`) on one solver thread and on
    ``threads`` (``POUR_GYM_THREADS``, which takes effect when numba starts: each run in its
    own process), alternated ``rounds`` times so that the machine's drifts fall on both."""
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_NUM_THREADS",)}
    rates: dict[int, list[float]] = {1: [], threads: []}
    for _ in range(rounds):
        for n in rates:
            out = subprocess.run(
                [sys.executable, "-c", _PHYSICS_CHILD],
                env={**env, "POUR_GYM_THREADS": str(n)},
                capture_output=True,
                text=True,
                check=True,
            )
            rates[n].append(json.loads(out.stdout.strip().splitlines()[-1])["control_steps_per_s"])
    one, many = float(np.mean(rates[1])), float(np.mean(rates[threads]))
    return {"threads": threads, "rates": rates, "one": one, "many": many, "speedup": many / one}


def print_threads(r: dict) -> None:
    n = r["threads"]
    print(f"threads: the particle liquid's solver on 1 and {n} threads (physics bench, alternated)")
    for k, v in r["rates"].items():
        print(f"  {k} thread(s)  control steps/s  {', '.join(f'{x:.2f}' for x in v)}")
    print(f"  {n} threads / 1               {r['speedup']:.2f}x")


def print_physics(r: dict) -> None:
    print(
        f"physics ({r['liquid_model']}): {r['volume_ml']:.0f} ml water, small_opening bottle "
        f"-> blue cup, tilt {r['angle_deg']:.0f} deg, hold, back"
    )
    if r["particles"]:
        print(f"  particles                   {r['particles']}")
    print(
        f"  control steps ({r['control_hz']:.0f} Hz)       {r['control_steps']}  "
        f"({r['substeps_per_control_step']} substeps each)"
    )
    if r["particles"]:
        print(f"  us per particle-substep     {r['us_per_particle_substep']:.2f}")
    print(f"  wall ms per control step    {r['ms_per_control_step']:.1f}")
    print(f"  control steps/s             {r['control_steps_per_s']:.2f}")
    print(f"  realtime factor             {r['realtime_factor']:.2f}")
    print(
        f"  reset (settle) s            {r['reset_cold_s']:.2f} cold, "
        f"{r['reset_cached_s'] * 1e3:.1f} ms cached"
    )
    print(f"  poured / spilled ml         {r['poured_ml']:.1f} / {r['spilled_ml']:.1f}")


def bench_sensing(frames: int = 50) -> dict:  # the sensor sees the same view of either model
    """Capture, perception and filter times on a 40 mm water pre-fill in the blue cup: the
    per-step capture (the part of the crop the measurement reads), the whole crop, the reset's
    full frame and cup detection."""
    from pour_gym.sensing.height import HeightSensing

    world = PourWorld("water", "small_opening", "blue", WorldConfig(liquid_model="flow"))
    world.reset(300.0, 40.0)
    rng = np.random.default_rng(0)
    sensing = HeightSensing(world)
    sensing.reset(rng)  # finds the cup: the per-step window
    sensor, view, win = sensing.sensor, world.liquid.view(), sensing._window

    def per_frame(fn, n=frames):
        fn()
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t0) / n * 1e3

    def traced(**kw):
        sensor._trace_cache.clear()  # while liquid pours the surface moves every step
        return sensor.capture(view, rng, **kw)

    full = sensor.capture(view, rng, full=True)
    out = {
        "window": f"{win.width}x{win.height}",
        "crop": f"{sensor.crop.width}x{sensor.crop.height}",
        "step_ms": per_frame(lambda: sensor.capture(view, rng, window=win)),
        "step_traced_ms": per_frame(lambda: traced(window=win)),
        "crop_ms": per_frame(lambda: sensor.capture(view, rng)),
        "crop_traced_ms": per_frame(traced),
        "full_ms": per_frame(lambda: sensor.capture(view, rng, full=True), 10),
        "find_cup_ms": per_frame(lambda: sensing.estimator.find_cup(full, rng), 10),
    }
    frame = sensor.capture(view, rng, window=win)
    out["perception_filter_ms"] = per_frame(
        lambda: sensing.filter.step(sensing.estimator.measure(frame).height_mm)
    )
    world.close()
    return out


def bench_reset(resets: int = 20, liquid_model: str = "flow", seed: int = 0) -> dict:
    """``Pour-v1.reset`` over random tasks, once every world has been built (and, for the
    particles, every settled fill is cached), ms."""
    import gymnasium as gym

    import pour_gym  # noqa: F401

    env = gym.make("Pour-v1", liquid_model=liquid_model)
    for k in range(resets):  # the same tasks, first visit: worlds built, settles cached
        env.reset(seed=seed + k)
    times = []
    for k in range(resets):
        t0 = time.perf_counter()
        env.reset(seed=seed + k)
        times.append(time.perf_counter() - t0)
    env.close()
    t = np.array(times) * 1e3
    return {
        "liquid_model": liquid_model,
        "resets": resets,
        "mean_ms": float(t.mean()),
        "median_ms": float(np.median(t)),
        "max_ms": float(t.max()),
    }


def print_reset(r: dict) -> None:
    print(f"reset: Pour-v1 liquid_model={r['liquid_model']}, {r['resets']} random tasks, warm")
    print(
        f"  reset ms (mean, median, max) {r['mean_ms']:.1f}, {r['median_ms']:.1f}, "
        f"{r['max_ms']:.1f}"
    )


def _episodes(env, episodes: int, seed: int, policy: str) -> tuple[int, float, list, float]:
    """Steps, step wall time, reset times and the split of the step time (share of the sensing)."""
    from agents.p_controller import PController

    u = env.unwrapped
    rng = np.random.default_rng(seed)
    agent = PController()
    steps, step_time, resets, sense = 0, 0.0, [], 0.0
    for ep in range(episodes):
        t0 = time.perf_counter()
        obs, info = env.reset(seed=seed + ep)
        resets.append(time.perf_counter() - t0)
        sensing = u.sensing  # None with the camera off
        if sensing is not None:
            step_fn = sensing.step

            def timed(rng_, _f=step_fn):
                nonlocal sense
                t = time.perf_counter()
                out = _f(rng_)
                sense += time.perf_counter() - t
                return out

            sensing.step = timed  # the bench's own instrument, removed below
        state, done = None, False
        t0 = time.perf_counter()
        while not done:
            if policy == "random":
                action = rng.uniform(-1, 1, 1).astype(np.float32)
            else:
                action, state = agent.predict(obs, state)
            obs, _, term, trunc, info = env.step(action)
            steps += 1
            done = term or trunc
        step_time += time.perf_counter() - t0
        if sensing is not None:
            del sensing.step
    return steps, step_time, resets, sense


def bench_env(
    episodes: int = 2,
    seed: int = 0,
    liquid_model: str = "particles",
    policy: str = "p-controller",
    env_kwargs: dict | None = None,
) -> dict:
    """Env steps/s of Pour-v1 (random tasks; ``env_kwargs`` added, e.g. the state rung without
    the camera) over whole episodes, with the P-controller or uniform random actions; reset
    time apart; the share of the sensing in a step."""
    import gymnasium as gym

    import pour_gym  # noqa: F401

    env = gym.make("Pour-v1", liquid_model=liquid_model, **(env_kwargs or {}))
    env.reset(seed=seed + 10_000)  # compile and load the kernels and caches outside the timing
    for _ in range(30):
        env.step(np.array([1.0], np.float32))
    with replay.CACHE.off():  # every step solved (bench_replay times the replay)
        steps, step_time, resets, sense = _episodes(env, episodes, seed, policy)
    dt = env.unwrapped.world.control_dt
    env.close()
    return {
        "liquid_model": liquid_model,
        "env_kwargs": dict(env_kwargs or {}),
        "episodes": episodes,
        "steps": steps,
        "policy": policy,
        "steps_per_s": steps / step_time,
        "realtime_factor": steps * dt / step_time,
        "reset_s": float(np.mean(resets)),
        "reset_median_s": float(np.median(resets)),
        "sensing_ms": sense / steps * 1e3,
        "rest_ms": (step_time - sense) / steps * 1e3,
    }


def bench_randomize(episodes: int = 10, seed: int = 0) -> dict:
    """Flow env steps/s with ``randomize=True`` against the nominal env, the P-controller on the
    same seeds, episodes alternated (nominal, randomised, ...) so that the machine's drifts fall
    on both alike; resets timed apart."""
    import gymnasium as gym

    import pour_gym  # noqa: F401

    envs = {
        "nominal": gym.make("Pour-v1", liquid_model="flow"),
        "randomized": gym.make("Pour-v1", liquid_model="flow", randomize=True),
    }
    tot = {k: [0, 0.0, []] for k in envs}  # steps, step time, reset times
    for env in envs.values():  # load the kernels and caches outside the timing
        env.reset(seed=seed + 10_000)
        for _ in range(30):
            env.step(np.array([1.0], np.float32))
    for ep in range(episodes):
        for name, env in envs.items():
            steps, step_time, resets, _ = _episodes(env, 1, seed + ep, "p-controller")
            tot[name][0] += steps
            tot[name][1] += step_time
            tot[name][2] += resets
    for env in envs.values():
        env.close()
    rate = {k: v[0] / v[1] for k, v in tot.items()}
    return {
        "episodes": episodes,
        "nominal_steps_per_s": rate["nominal"],
        "randomized_steps_per_s": rate["randomized"],
        "cost_percent": 100.0 * (1.0 - rate["randomized"] / rate["nominal"]),
        "nominal_reset_ms": 1e3 * float(np.mean(tot["nominal"][2])),
        "randomized_reset_ms": 1e3 * float(np.mean(tot["randomized"][2])),
    }


def print_randomize(r: dict) -> None:
    print(f"randomize: Pour-v1 flow, P-controller, {r['episodes']} episodes each, alternated")
    print(
        f"  env steps/s nominal / randomize=True   {r['nominal_steps_per_s']:.2f} / "
        f"{r['randomized_steps_per_s']:.2f}  (cost {r['cost_percent']:+.1f} %)"
    )
    print(
        f"  reset ms nominal / randomize=True      {r['nominal_reset_ms']:.1f} / "
        f"{r['randomized_reset_ms']:.1f}  (a world and a camera built per draw)"
    )


#: (backend, workers) of :func:`bench_train`, the first the baseline.
TRAIN_SETUPS = (("local", 1), ("ray", 1), ("ray", 2))


def bench_train(liquid_model: str = "particles", steps_per_env: int = 64, seed: int = 0) -> dict:
    """Training's env steps/s (PPO, ``pour-gym train``'s vector env) with one local worker and
    on a local Ray with 1 and 2 actors: per setup, one rollout of ``steps_per_env`` per env to
    start the workers (compiled kernels loaded, the first resets), then two rollouts and their
    updates timed."""
    from stable_baselines3 import PPO

    from agents.training.tasks import make_env

    out = {"liquid_model": liquid_model, "steps_per_env": steps_per_env, "setups": []}
    for backend, workers in TRAIN_SETUPS:
        venv = make_env(liquid_model, workers, seed, {}, None, backend)
        try:
            n = steps_per_env * workers
            kw = {"n_steps": steps_per_env, "batch_size": min(64, n), "n_epochs": 1}
            model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **kw)
            model.learn(n)
            t0 = time.perf_counter()
            model.learn(2 * n, reset_num_timesteps=False)
            wall = time.perf_counter() - t0
        finally:
            venv.close()
        out["setups"].append(
            {"backend": backend, "workers": workers, "steps": 2 * n, "steps_per_s": 2 * n / wall}
        )
    base = out["setups"][0]["steps_per_s"]
    for r in out["setups"]:
        r["speedup"] = r["steps_per_s"] / base
    out["ray2_speedup"] = out["setups"][-1]["speedup"]
    return out


#: The learners ``--part train --liquid-model flow`` times: (label, algo, config, workers).
LEARNERS = (
    ("PPO, 8 envs in 1 process", "ppo", "configs/trials/ppo_markov.yml", 1),
    ("PPO, 8 envs in 2 processes", "ppo", "configs/trials/ppo_markov.yml", 2),
    ("PPO, 2 envs in 2 processes", "ppo", "configs/benchmark/ppo.yml", 2),
    ("SAC, 1 env", "sac", "configs/benchmark/sac.yml", 1),
)


def bench_learners(liquid_model: str = "flow", steps: int = 4096, seed: int = 0) -> dict:
    """Training's env steps/s with each learner's own settings (its config: envs, batch,
    updates), updates included: per learner ``steps`` env steps learnt after as many untimed
    (the envs built, the kernels loaded; SAC past its ``learning_starts``). The configs are the
    repository's (``configs/``), read relative to the working directory or the checkout."""
    from pathlib import Path

    import torch

    from agents.training.config import algo_class, algo_kwargs, load_config, parse_value, policy_of
    from agents.training.tasks import make_env

    root = Path(__file__).resolve().parents[2]
    torch.set_num_threads(1)  # one core a learner, the envs' processes the parallelism
    out = {"liquid_model": liquid_model, "steps": steps, "learners": []}
    for label, algo, config, workers in LEARNERS:
        cfg = load_config(root / config)
        env_kwargs = dict(cfg.get("env_kwargs") or {})
        env_kwargs.pop("liquid_model", None)
        n_envs = max(int(cfg["n_envs"]), workers)
        venv = make_env(liquid_model, n_envs, seed, env_kwargs, workers=workers)
        norm = parse_value(cfg.get("normalize", False))
        if norm:
            from stable_baselines3.common.vec_env import VecNormalize

            venv = VecNormalize(venv, **(norm if isinstance(norm, dict) else {}))
        try:
            model = algo_class(algo)(
                policy_of(cfg), venv, seed=seed, device="cpu", verbose=0, **algo_kwargs(cfg)
            )
            model.learn(steps)
            t0 = time.perf_counter()
            model.learn(steps, reset_num_timesteps=False)
            wall = time.perf_counter() - t0
        finally:
            venv.close()
        out["learners"].append(
            {"label": label, "algo": algo, "config": config, "steps_per_s": steps / wall}
        )
    out["ppo_steps_per_s"] = max(r["steps_per_s"] for r in out["learners"] if r["algo"] == "ppo")
    return out


def print_learners(r: dict) -> None:
    print(
        f"train: learners on Pour-v1 liquid_model={r['liquid_model']}, {r['steps']} env steps "
        "timed after as many, updates included"
    )
    for s in r["learners"]:
        print(f"  {s['label']:<28} {s['steps_per_s']:8.1f} env steps/s  ({s['config']})")


def print_train(r: dict) -> None:
    print(
        f"train: PPO's rollouts on Pour-v1 liquid_model={r['liquid_model']}, "
        f"{r['steps_per_env']} steps per env and rollout, two rollouts timed"
    )
    for s in r["setups"]:
        print(
            f"  {s['backend']:<5} {s['workers']} worker(s)            {s['steps_per_s']:8.2f} "
            f"env steps/s  ({s['speedup']:.2f}x one local worker)"
        )


def bench_replay(
    targets_mm: tuple[float, ...] = (40.0, 50.0, 40.0),
    cups: tuple[str, ...] = ("blue", "blue", "text"),
    volume_ml: float = 400.0,
) -> dict:
    """Particle pours of the paper's controller from the same fill (water, small bottle,
    ``volume_ml``) to ``targets_mm`` in ``cups``, the replay cache emptied first: each pour
    replays the earlier ones' steps while their commands agree, in another empty cup the
    steps before the liquid comes near it (:mod:`pour_gym.liquid.replay`).

    Returns:
        ``pours``: per pour (cup, target mm, control steps, steps replayed, wall s).
    """
    import gymnasium as gym

    import pour_gym  # noqa: F401
    from agents.p_controller import PController

    env = gym.make(
        "Pour-v1", liquid="water", bottle="small_opening", cup="blue", initial_volume_ml=volume_ml
    )
    for cup in dict.fromkeys(cups):  # build each world and load the kernels outside the timing
        env.reset(seed=0, options={"cup": cup})
        env.step(np.array([1.0], np.float32))
    replay.CACHE.clear()
    agent = PController()
    pours = []
    for k, (target, cup) in enumerate(zip(targets_mm, cups, strict=True)):
        hits = replay.CACHE.hits
        t0 = time.perf_counter()
        obs, _ = env.reset(seed=k, options={"target_height_mm": target, "cup": cup})
        state, done, steps = None, False, 0
        while not done:
            action, state = agent.predict(obs, state)
            obs, _, term, trunc, _ = env.step(action)
            steps += 1
            done = term or trunc
        pours.append((cup, target, steps, replay.CACHE.hits - hits, time.perf_counter() - t0))
    env.close()
    return {"volume_ml": volume_ml, "pours": pours}


def print_replay(r: dict) -> None:
    print(
        f"replay: Pour-v1 particles, paper's controller, {r['volume_ml']:.0f} ml water, "
        "small_opening, the same fill in turn"
    )
    for cup, target, steps, hits, wall in r["pours"]:
        print(
            f"  {cup:>9} cup, target {target:.0f} mm: {steps} steps, {hits} replayed, "
            f"{wall:.1f} s ({steps / wall:.1f} steps/s)"
        )


# Steps taken before the vector bench's clock starts: each process's first step loads the
# step's compiled kernels from numba's cache (~40 ms, a fixed cost that would weigh more on the
# shorter run of two processes than on one); the bench times the steady state.
WARM_STEPS = 300


def _every_world() -> list[dict]:
    """Reset options naming each liquid, bottle and cup once (the env builds a world per
    combination, ~1 s each the first time; a long run has built them all)."""
    from pour_gym.world.catalog import BOTTLES, CUPS, LIQUIDS

    return [
        {"liquid": liquid, "bottle": bottle, "cup": cup}
        for liquid in LIQUIDS
        for bottle in BOTTLES
        for cup in CUPS
    ]


def _warm_env(liquid_model: str, seed: int):
    """A Pour-v1 with every world built and ``WARM_STEPS`` random steps taken."""
    import gymnasium as gym

    import pour_gym  # noqa: F401

    env = gym.make("Pour-v1", liquid_model=liquid_model)
    for k, options in enumerate(_every_world()):  # the steady state of a long run
        env.reset(seed=seed + k, options=options)
    env.reset(seed=seed)  # back to random tasks
    rng = np.random.default_rng(seed)
    for _ in range(WARM_STEPS):
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, (1,)).astype(np.float32))
        if term or trunc:
            env.reset()
    return env


def _solo_steps(steps: int, liquid_model: str, seed: int) -> tuple[float, np.ndarray]:
    """One env in this process, random actions, resets included: steps/s, and the wall time
    (s) of each call in the order made, a reset its own entry (a vector env's next-step
    autoreset gives a reset a step of its own)."""
    env = _warm_env(liquid_model, seed)
    rng = np.random.default_rng(seed + 1)
    calls = []
    t0 = time.perf_counter()
    for _ in range(steps):
        t = time.perf_counter()
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, (1,)).astype(np.float32))
        calls.append(time.perf_counter() - t)
        if term or trunc:
            t = time.perf_counter()
            env.reset()
            calls.append(time.perf_counter() - t)
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate, np.array(calls)


def lockstep_ceiling(a: np.ndarray, b: np.ndarray) -> float:
    """The most two envs stepped in lockstep (as a synchronous or async vector env steps
    them: each step waits for the slower of the two) can give over one env, with messaging
    free: ``(sum a + sum b) / sum max(a, b)`` over the calls both made, ``a`` and ``b`` the
    wall times (s) of each env's calls in order. 2.0 when every call costs the same."""
    k = min(len(a), len(b))
    a, b = np.asarray(a[:k]), np.asarray(b[:k])
    return float((a.sum() + b.sum()) / np.maximum(a, b).sum())


def bench_vec(steps: int = 3000, liquid_model: str = "flow", seed: int = 0) -> dict:
    """A 2-process async vector env against a 1-process one, random actions, resets
    included, every world (liquid x bottle x cup) built first and 300 steps taken; beside it,
    what two independent processes stepping an env each give against one (the machine's own
    ceiling for two processes), and what lockstep allows those two envs' step times (the
    ceiling of any vector env that steps them together)."""
    from concurrent.futures import ProcessPoolExecutor

    import gymnasium as gym

    import pour_gym  # noqa: F401

    out = {}
    for n in (1, 2):
        venv = gym.make_vec(
            "Pour-v1", num_envs=n, vectorization_mode="async", liquid_model=liquid_model
        )
        for k, options in enumerate(_every_world()):  # every world built in every process
            venv.reset(seed=seed + n * k, options=options)
        venv.reset(seed=seed)  # back to random tasks
        rng = np.random.default_rng(seed)
        for _ in range(WARM_STEPS):
            venv.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
        t0 = time.perf_counter()
        for _ in range(steps // n):
            venv.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
        out[n] = (steps // n) * n / (time.perf_counter() - t0)
        venv.close()
    with ProcessPoolExecutor(2) as pool:
        solo = pool.submit(_solo_steps, steps, liquid_model, seed).result()[0]
        pair = [pool.submit(_solo_steps, steps, liquid_model, seed + k) for k in (1, 2)]
        (rate_a, calls_a), (rate_b, calls_b) = (f.result() for f in pair)
    return {
        "liquid_model": liquid_model,
        "one": out[1],
        "two": out[2],
        "scaling": out[2] / out[1],
        "solo": solo,
        "independent_pair": rate_a + rate_b,
        "independent_scaling": (rate_a + rate_b) / solo,
        "lockstep_ceiling": lockstep_ceiling(calls_a, calls_b),
    }


def print_vec(r: dict) -> None:
    print(
        f"vector env: gym.make_vec(async) liquid_model={r['liquid_model']}, random actions, "
        "resets included, worlds built"
    )
    print(f"  1 process steps/s           {r['one']:.1f}")
    print(f"  2 processes steps/s         {r['two']:.1f}  ({r['scaling']:.2f}x)")
    print(f"  2 processes vs a plain env  {r['two'] / r['solo']:.2f}x  (one env, no vector env)")
    print(
        f"  2 independent envs steps/s  {r['independent_pair']:.1f}  "
        f"({r['independent_scaling']:.2f}x one alone, {r['solo']:.1f}: the machine's ceiling)"
    )
    print(
        f"  lockstep ceiling            {r['lockstep_ceiling']:.2f}x  (those two envs' step times "
        "in step with each other, messaging free)"
    )


def print_sensing(r: dict) -> None:
    print("sensing: water 40 mm in the blue cup")
    print(
        f"  capture per step {r['window']:<7} ms {r['step_ms']:.2f} surface at rest, "
        f"{r['step_traced_ms']:.2f} surface moving"
    )
    print(
        f"  capture crop {r['crop']:<8}    ms {r['crop_ms']:.2f} surface at rest, "
        f"{r['crop_traced_ms']:.2f} surface moving"
    )
    print(f"  capture full 640x480       ms {r['full_ms']:.1f}")
    print(f"  cup detection (full frame) ms {r['find_cup_ms']:.1f}")
    print(f"  perception + filter        ms {r['perception_filter_ms']:.2f}")


#: The speed targets ``pour-gym bench`` checks: (label, result key, value key, bound, at least).
TARGETS = (
    ("Pour-v1 flow, P-controller, env steps/s", "env_flow_p-controller", "steps_per_s", 1000, True),
    ("Pour-v1 flow, random actions, env steps/s", "env_flow_random", "steps_per_s", 1000, True),
    ("reset, flow, ms (mean)", "reset_flow", "mean_ms", 50, False),
    ("reset, particles, ms (mean, settle cached)", "reset_particles", "mean_ms", 300, False),
    ("particle liquid, control steps/s", "physics_particles", "control_steps_per_s", 13.5, True),
    ("2-process vector env / 1 process", "vec", "scaling", 1.8, True),
    ("randomize=True, cost in flow env steps/s, %", "randomize", "cost_percent", 5.0, False),
    ("train, particles: ray 2 workers / 1 local", "train", "ray2_speedup", 1.7, True),
    ("particle liquid, 2 solver threads / 1", "threads", "speedup", 2.0, True),
    ("train, flow: PPO env steps/s, updates included", "learners", "ppo_steps_per_s", 1500, True),
)


def print_targets(results: dict) -> None:
    """The targets measured in this run, the value and whether it is met."""
    rows = [t for t in TARGETS if t[1] in results]
    if not rows:
        return
    print("targets")
    for label, key, field, bound, at_least in rows:
        v = results[key][field]
        ok = v >= bound if at_least else v <= bound
        sign = ">=" if at_least else "<="
        print(f"  {label:<44} {v:9.2f}  ({sign} {bound}: {'met' if ok else 'NOT met'})")


def print_env(r: dict) -> None:
    print(
        f"env: Pour-v1 liquid_model={r['liquid_model']} (random tasks), {r['policy']}, "
        f"{r['episodes']} episodes"
        + "".join(f", {k}={v}" for k, v in r.get("env_kwargs", {}).items())
    )
    print(f"  env steps/s                 {r['steps_per_s']:.2f}  ({r['steps']} steps)")
    print(f"  realtime factor             {r['realtime_factor']:.2f}")
    print(f"  step ms: sensing / rest     {r['sensing_ms']:.2f} / {r['rest_ms']:.2f}")
    print(
        f"  reset ms (mean, median)     {r['reset_s'] * 1e3:.1f}, {r['reset_median_s'] * 1e3:.1f}"
    )
