"""The held-out tasks a run is evaluated on, the vector env it trains in, and the evaluation
of a policy on those tasks (deterministic episodes, the env as users get it)."""

from __future__ import annotations

import numpy as np

from agents.training.config import ENV_ID

#: Held-out evaluation tasks: (liquid, bottle, cup, initial volume ml, target mm, pre-fill mm,
#: seed). Volumes and targets lie between the paper's grid values, and none is a tuning pour.
EVAL_TASKS = (
    ("water", "small_opening", "blue", 325.0, 35.0, 0.0, 9001),
    ("milk", "small_opening", "text", 275.0, 45.0, 0.0, 9002),
    ("olive_oil", "wide_opening", "patterned", 425.0, 25.0, 0.0, 9003),
    ("orange_juice", "small_opening", "patterned", 475.0, 55.0, 0.0, 9004),
    ("carbonated_water", "wide_opening", "blue", 475.0, 65.0, 0.0, 9005),
    ("milk", "wide_opening", "blue", 225.0, 25.0, 0.0, 9006),
    ("water", "small_opening", "text", 425.0, 55.0, 0.0, 9007),
    ("milk", "small_opening", "patterned", 375.0, 35.0, 0.0, 9008),
    ("water", "wide_opening", "patterned", 375.0, 45.0, 0.0, 9009),
    ("olive_oil", "small_opening", "text", 325.0, 55.0, 0.0, 9010),
    ("carbonated_water", "small_opening", "patterned", 475.0, 35.0, 15.5, 9011),
    ("milk", "wide_opening", "text", 375.0, 45.0, 22.5, 9012),
    ("orange_juice", "wide_opening", "blue", 425.0, 65.0, 0.0, 9013),
    ("water", "small_opening", "blue", 475.0, 55.0, 27.5, 9014),
    ("milk", "small_opening", "blue", 325.0, 25.0, 12.5, 9015),
    ("olive_oil", "wide_opening", "blue", 275.0, 35.0, 0.0, 9016),
    # Low targets with transparent liquids in empty cups, where the camera first sees the
    # liquid centimetres deep, and more of the rest.
    ("water", "small_opening", "text", 375.0, 25.0, 0.0, 9017),
    ("carbonated_water", "small_opening", "blue", 475.0, 25.0, 0.0, 9018),
    ("water", "wide_opening", "blue", 275.0, 25.0, 0.0, 9019),
    ("olive_oil", "small_opening", "text", 425.0, 25.0, 0.0, 9020),
    ("water", "small_opening", "patterned", 325.0, 25.0, 0.0, 9021),
    ("carbonated_water", "wide_opening", "text", 425.0, 35.0, 0.0, 9022),
    ("water", "small_opening", "blue", 425.0, 35.0, 0.0, 9023),
    ("orange_juice", "small_opening", "text", 325.0, 25.0, 0.0, 9024),
    ("milk", "small_opening", "blue", 475.0, 65.0, 0.0, 9025),
    ("water", "wide_opening", "text", 475.0, 45.0, 17.5, 9026),
    ("olive_oil", "small_opening", "blue", 375.0, 45.0, 0.0, 9027),
    ("carbonated_water", "small_opening", "patterned", 425.0, 55.0, 0.0, 9028),
    ("orange_juice", "wide_opening", "patterned", 375.0, 35.0, 12.5, 9029),
    ("water", "small_opening", "blue", 475.0, 65.0, 0.0, 9030),
    ("milk", "wide_opening", "patterned", 425.0, 55.0, 0.0, 9031),
    ("olive_oil", "wide_opening", "text", 475.0, 65.0, 22.5, 9032),
)


def heldout_tasks(n: int = len(EVAL_TASKS)) -> tuple:
    """``n`` held-out tasks: :data:`EVAL_TASKS` first, then tasks drawn (a fixed seed) from the
    env's distribution, off the grid: liquid, bottle and cup uniform, the cup empty or (half
    of them) pre-filled 10-30 mm, volumes of 200-500 ml in 5 ml steps (never one of the paper's
    values) and targets of 20-70 mm in 0.5 mm steps (never one of the paper's values), none a
    tuning pour (:data:`pour_gym.task.TUNING_POURS`), under the paper's rules. More tasks make
    the choice of the best checkpoint less a matter of a few hard pours (each task is one
    deterministic pour).

    Raises:
        ValueError: if ``n`` is not in [1, 1000].
    """
    from pour_gym.task import PAPER_TARGETS_MM, PAPER_VOLUMES_ML, TUNING_POURS, Task
    from pour_gym.world.catalog import BOTTLES, CUPS, LIQUIDS

    if not 1 <= int(n) <= 1000:
        raise ValueError(f"--eval-tasks must be in [1, 1000], got {n}")
    tasks = list(EVAL_TASKS[: int(n)])
    seen = {t[:6] for t in tasks}
    rng = np.random.default_rng(9100)
    while len(tasks) < int(n):
        liquid, bottle, cup = (str(rng.choice(sorted(c))) for c in (LIQUIDS, BOTTLES, CUPS))
        pre = round(float(rng.uniform(10.0, 30.0)) * 2) / 2 if rng.random() < 0.5 else 0.0
        vol = float(5 * rng.integers(40, 101))
        tgt = round(float(rng.uniform(20.0, 70.0)) * 2) / 2
        task = (liquid, bottle, cup, vol, tgt, pre)
        if vol in PAPER_VOLUMES_ML or tgt in PAPER_TARGETS_MM or task in seen:
            continue
        if task[:5] in TUNING_POURS:
            continue
        try:
            Task(*task).validate()
        except ValueError:
            continue
        seen.add(task)
        tasks.append((*task, 9100 + len(tasks)))
    return tuple(tasks)


def make_env(
    liquid_model: str,
    n_envs: int,
    seed: int,
    env_kwargs: dict | None = None,
    residual: dict | None = None,
    backend: str = "local",
    address: str | None = None,
    workers: int | None = None,
    devices: list | None = None,
):
    """The vector env of ``n_envs`` envs: one subprocess each for as many ``workers``, in
    ``workers`` equal groups of subprocesses for fewer
    (:class:`~agents.training.grouped_vec_env.GroupedSubprocVecEnv`), all in this process for
    one (default when ``n_envs`` is 1; each layout's envs return the same to the bit),
    or with ``backend="ray"`` one Ray actor per worker (:class:`~.ray_vec_env.RayVecEnv`, on a
    local Ray or the cluster at ``address``); each env wrapped in
    :class:`agents.residual.ResidualAction` when ``residual`` (its kwargs) is given, inside
    it the training ``devices`` (:func:`agents.training.shaping.devices_of`)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    kwargs = {**(env_kwargs or {}), "liquid_model": liquid_model}
    workers = n_envs if workers is None else workers
    cls, cls_kwargs = (SubprocVecEnv if workers > 1 else DummyVecEnv), None
    if 1 < workers < n_envs:
        from agents.training.grouped_vec_env import GroupedSubprocVecEnv

        cls, cls_kwargs = GroupedSubprocVecEnv, {"workers": workers}
    if backend == "ray":
        from agents.training.ray_vec_env import RayVecEnv

        cls, cls_kwargs = RayVecEnv, {"address": address}
    return make_vec_env(
        f"pour_gym:{ENV_ID}",
        n_envs=n_envs,
        seed=seed,
        vec_env_cls=cls,
        vec_env_kwargs=cls_kwargs,
        env_kwargs=kwargs,
        wrapper_class=None if residual is None and not devices else training_wrapper,
        wrapper_kwargs={"residual": residual, "devices": devices or []},
    )


def training_wrapper(env, residual: dict | None = None, devices: list | None = None):
    """``env`` in the training devices, then in the residual wrapper (when given)."""
    from agents.training.shaping import wrap_devices

    env = wrap_devices(env, devices or [])
    return env if residual is None else residual_wrapper(env, **residual)


def residual_wrapper(env, **kwargs):
    from agents.residual import ResidualAction

    return ResidualAction(env, **kwargs)


def evaluate_policy_on_tasks(
    model,
    vecnorm,
    liquid_model: str,
    env_kwargs: dict | None = None,
    tasks=EVAL_TASKS,
    residual: dict | None = None,
    per_task: bool = False,
    devices: list | None = None,
) -> dict:
    """Deterministic episodes on fixed tasks: mean abs height error (mm), spill (ml), success
    (fraction), pour time (s, the episode's length).

    ``residual``: the kwargs of :class:`agents.residual.ResidualAction` the model acts in.
    ``devices``: the run's training devices; those that shape the model's observation
    (:func:`agents.training.shaping.observation_devices`: its frame history, the privileged
    entries of an asymmetric critic) wrap the env, the others not.
    ``per_task``: also return each task's ``abs_error_mm``, ``spill_ml``, ``success`` and
    ``pour_time_s`` under ``"tasks"`` (a list in the tasks' order).
    """
    import gymnasium as gym

    import pour_gym  # noqa: F401

    errs, spills, succ, times = [], [], [], []
    kwargs = {**(env_kwargs or {}), "liquid_model": liquid_model}
    from agents.training.shaping import observation_devices, wrap_devices

    env = wrap_devices(gym.make(ENV_ID, **kwargs), observation_devices(devices))
    if residual is not None:
        env = residual_wrapper(env, **residual)
    for liquid, bottle, cup, vol, tgt, pre, seed in tasks:
        obs, info = env.reset(
            seed=seed,
            options={
                "liquid": liquid,
                "bottle": bottle,
                "cup": cup,
                "initial_volume_ml": vol,
                "target_height_mm": tgt,
                "initial_cup_height_mm": pre,
            },
        )
        done, state, steps = False, None, 0
        while not done:
            o = vecnorm.normalize_obs(obs) if vecnorm is not None else obs
            # The state is what a recurrent policy (or the P-controller's latch) carries.
            action, state = model.predict(
                o, state=state, episode_start=np.array([steps == 0]), deterministic=True
            )
            obs, _, term, trunc, info = env.step(action)
            done = term or trunc
            steps += 1
        times.append(steps * env.unwrapped.world.control_dt)
        errs.append(abs(info["true_height_mm"] - tgt))
        spills.append(info["spilled_ml"])
        succ.append(float(info["is_success"]))
    env.close()
    out = {
        "eval_mean_abs_error_mm": float(np.mean(errs)),
        "eval_spill_ml": float(np.mean(spills)),
        "eval_success_rate": float(np.mean(succ)),
        "eval_pour_time_s": float(np.mean(times)),
    }
    if per_task:
        out["tasks"] = [
            {"abs_error_mm": e, "spill_ml": sp, "success": su, "pour_time_s": t}
            for e, sp, su, t in zip(errs, spills, succ, times, strict=True)
        ]
    return out
