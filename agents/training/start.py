"""Where a new run starts: a policy's weights and statistics (``--init``), or a clone of a
teacher (``--pretrain``); each writes the run's row 0."""

from __future__ import annotations

import copy
import time

import numpy as np

from agents.training.folder import write_progress
from agents.training.spec import RunSpec
from agents.training.tasks import evaluate_policy_on_tasks


def load_policy(model, start) -> None:
    """``start``'s policy weights into ``model``'s, where the config's action has more entries
    than ``start``'s (a residual policy given a target offset): the shared entries keep
    ``start``'s output layer and noise, the new ones the fresh near-zero initialisation, so the
    policy starts by acting exactly as ``start`` did. The optimiser starts afresh.

    Raises:
        ValueError: on any other difference of shape (network sizes, fewer actions).
    """
    old_n = start.action_space.shape[0]
    new_n = model.action_space.shape[0]
    if old_n == new_n and start.observation_space.shape == model.observation_space.shape:
        model.set_parameters(start.get_parameters(), exact_match=True, device="cpu")
        return
    mine = model.policy.state_dict()
    theirs = start.policy.state_dict()
    grown = {"action_net.weight": 0, "action_net.bias": 0, "log_std": -1}
    inputs = ("mlp_extractor.policy_net.0.weight", "mlp_extractor.value_net.0.weight")
    for key, value in theirs.items():
        target = mine.get(key)
        if key in inputs and target is not None and target.shape[1] > value.shape[1]:
            # An asymmetric critic's extra inputs: zero weights, so both start as ``start``.
            mine[key] = target.new_zeros(target.shape)
            mine[key][:, : value.shape[1]] = value
            continue
        if target is None or (target.shape != value.shape and key not in grown):
            raise ValueError(f"--init: parameter {key} of shape {tuple(value.shape)} does not fit")
        if target.shape == value.shape:
            mine[key] = value.clone()
        elif new_n > old_n:
            axis = grown[key] % value.ndim
            index = [slice(None)] * value.ndim
            index[axis] = slice(0, old_n)
            mine[key][tuple(index)] = value
        else:
            raise ValueError(f"--init: {old_n} actions cannot start a policy of {new_n}")
    model.policy.load_state_dict(mine)


def write_row_zero(model, spec: RunSpec, wall_s: float = 0.0) -> dict:
    """The held-out score of the run's starting policy, written as ``progress.csv``'s row 0;
    returns it."""
    res = evaluate_policy_on_tasks(
        model,
        model.get_vec_normalize_env(),
        spec.liquid_model,
        spec.env_kwargs,
        spec.eval_tasks,
        spec.residual,
        devices=spec.devices,
    )
    write_progress(spec.out, {"timesteps": 0, "wall_s": wall_s, **res})
    return res


def from_policy(model, venv, spec: RunSpec, used: dict) -> None:
    """Start ``model`` from the ``--init`` policy (:func:`load_policy`) and its observation
    statistics; write its held-out score as row 0.

    Raises:
        ValueError: if the policy's observations or actions do not fit the config's env.
    """
    start, init, normalize = spec.start, spec.init, spec.normalize
    # A plain policy's observation may be an asymmetric critic's first entries: the
    # new ones start with zero weights (the critic learns to use them).
    n_start = start.model.observation_space.shape[0]
    grows = getattr(model.policy, "actor_inputs", None) == n_start
    if not grows and start.model.observation_space.shape != model.observation_space.shape:
        raise ValueError(
            f"--init {init}: observations of shape {start.model.observation_space.shape}, "
            f"the config's env gives {model.observation_space.shape} (a residual policy "
            "needs the config's env_wrapper, a plain one a config without it)"
        )
    load_policy(model, start.model)
    if normalize and start.vecnormalize is not None:
        rms = start.vecnormalize.obs_rms
        n_new = model.observation_space.shape[0] - len(rms.mean)
        if n_new > 0:  # the privileged entries: already O(1), start at mean 0, var 1
            rms = copy.deepcopy(rms)
            rms.mean = np.concatenate([rms.mean, np.zeros(n_new)])
            rms.var = np.concatenate([rms.var, np.ones(n_new)])
        venv.obs_rms = rms
        venv.training = not spec.keep_obs_stats
    used["init"] = str(init)
    res = write_row_zero(model, spec)
    print(
        f"starting from {init}: held-out abs err {res['eval_mean_abs_error_mm']:.2f} mm,"
        f" success {res['eval_success_rate']:.0%}",
        flush=True,
    )


def from_clone(model, raw_venv, venv, spec: RunSpec, used: dict) -> float:
    """Clone the ``--pretrain`` teacher into ``model`` (:mod:`agents.training.pretrain`); write its
    held-out score as row 0. Returns the wall time it took, s (the run's clock starts there).
    """
    import agents.training.pretrain as bc

    t0 = time.perf_counter()
    fit = bc.pretrain(
        model,
        spec.teacher,
        raw_venv,
        venv if spec.normalize else None,
        spec.pretrain_episodes or bc.EPISODES,
    )
    used["pretrain"] = {
        "teacher": spec.pretrain,
        "epochs": bc.EPOCHS,
        "dagger_rounds": bc.DAGGER_ROUNDS,
        "log_std": bc.LOG_STD,
        **{k: round(v, 5) if isinstance(v, float) else v for k, v in fit.items()},
    }
    t_offset = time.perf_counter() - t0
    # (spec.residual is None: a teacher is cloned into a plain policy only.)
    res = write_row_zero(model, spec, round(t_offset, 1))
    print(
        f"pretrained on {fit['episodes']} episodes labelled by {spec.pretrain} "
        f"({fit['steps']} steps; teacher {fit['teacher_mean_abs_error_mm']:.2f} mm): "
        f"held-out abs err {res['eval_mean_abs_error_mm']:.2f} mm, success "
        f"{res['eval_success_rate']:.0%}",
        flush=True,
    )
    return t_offset
