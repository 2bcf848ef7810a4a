"""Behaviour cloning of a teacher agent into a fresh PPO policy, before PPO trains it.

``pour-gym train --pretrain p-controller-rate`` starts PPO from a policy that already pours: the
teacher (any :func:`agents.loader.load_agent` spec) runs whole episodes in the training env,
the policy's mean action is fitted to the teacher's actions (mean squared error), its value
function to the episodes' discounted returns, the observation normalisation to the collected
observations, and the action noise is set to ``log_std`` so that PPO explores around the
teacher instead of drowning it. Then DAgger rounds: the clone acts, the teacher labels the
states it visits, and the clone is refitted on everything; and the teacher's memory of its stop
is read from the observation (:class:`ObservedLatch`). Both matter here: each baseline
latches its stop ("target reached -> rotate back", kept even when the next noisy height reads
below the target again), which a memoryless policy sees only as an average of "tilt on" and
"rotate back" near the target; cloned from the teacher's own episodes alone it hovers there
until the time limit (held-out success 50 % on 8 tasks), with DAgger it returns the bottle
more often (38-100 %). PPO then optimises the env's reward from there. The policy still sees
only the observation; the teacher is not used after the pretraining.
"""

from __future__ import annotations

import numpy as np

#: Defaults of the pretraining (the CLI can override episodes).
EPISODES = 120
EPOCHS = 300
BATCH = 512
LEARNING_RATE = 1e-3
#: Log standard deviation of the policy's action noise after cloning (std 0.05 of the full
#: wrist speed: a tenth of a second of it moves the wrist by 0.3 deg).
LOG_STD = -3.0
#: DAgger rounds after the teacher's own episodes.
DAGGER_ROUNDS = 2
#: The labelling teacher counts the stop as latched while the wrist turns back faster than this
#: (rad/s, as observed): see :class:`ObservedLatch`.
LATCH_SPEED = 0.5


class ObservedLatch:
    """A baseline controller whose "target reached" latch is read from the observation.

    The paper's controller remembers that it stopped; a memoryless policy cannot, and cloned
    from the remembering teacher it averages "tilt on" and "rotate back" where a noisy height
    crosses the target again, and hovers there. This teacher takes the stop as latched while
    the observed wrist velocity is below ``-LATCH_SPEED`` (it turns back at full speed once
    stopped, and never that fast before), so every label is a function of the observation.
    Other agents are used as they are.
    """

    def __init__(self, agent) -> None:
        self.agent = agent

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if not hasattr(self.agent, "_act"):
            return self.agent.predict(observation, state, episode_start, deterministic)
        from pour_gym.env import OBS_INDEX

        obs = np.asarray(observation, np.float64).reshape(-1, len(OBS_INDEX))
        latched = obs[:, OBS_INDEX["wrist_velocity"]] < -LATCH_SPEED
        acts = np.array(
            [[self.agent._act(o, bool(d))[0]] for o, d in zip(obs, latched, strict=True)]
        )
        return acts.astype(np.float32), None


def collect(
    teacher, venv, episodes: int, gamma: float, student=None, progress: bool = True
) -> dict:
    """Run episodes in a vector env until ``episodes`` have finished, labelled by the teacher.

    Args:
        teacher: An agent with an SB3-like ``predict`` (it may keep state): its actions are the
            labels, and it acts unless ``student`` is given.
        venv: An SB3 vector env (no normalisation: raw observations).
        episodes: Finished episodes to keep.
        gamma: Discount of the returns, per step.
        student: obs -> actions; when given it acts (DAgger: the teacher labels the states the
            student visits) and the returns are the student's.
        progress: Show a progress bar.

    Returns:
        ``obs`` (N, obs_dim) raw observations, ``actions`` (N, 1) in [-1, 1], ``returns`` (N,)
        discounted returns of whole episodes, ``episodes``, ``mean_abs_error_mm``.
    """
    from tqdm import tqdm

    n = venv.num_envs
    obs = venv.reset()
    state, starts = None, np.ones(n, bool)
    streams = [dict(obs=[], act=[], rew=[]) for _ in range(n)]
    out_obs, out_act, out_ret, errors = [], [], [], []
    desc = "demonstrations" if student is None else "DAgger"
    bar = tqdm(total=episodes, unit="episode", desc=desc, disable=not progress)
    while len(errors) < episodes:
        action, state = teacher.predict(obs, state=state, episode_start=starts)
        action = np.asarray(action, np.float32).reshape(n, -1)
        act = action if student is None else np.asarray(student(obs), np.float32).reshape(n, -1)
        nxt, rew, dones, infos = venv.step(act)
        for i in range(n):
            streams[i]["obs"].append(obs[i])
            streams[i]["act"].append(action[i])
            streams[i]["rew"].append(float(rew[i]))
            if dones[i]:
                s = streams[i]
                ret, g = np.zeros(len(s["rew"])), 0.0
                for k in range(len(s["rew"]) - 1, -1, -1):
                    g = s["rew"][k] + gamma * g
                    ret[k] = g
                out_obs += s["obs"]
                out_act += s["act"]
                out_ret.append(ret)
                info = infos[i]
                errors.append(abs(info["true_height_mm"] - info["target_height_mm"]))
                streams[i] = dict(obs=[], act=[], rew=[])
                bar.update(1)
        starts = np.asarray(dones, bool)
        obs = nxt
    bar.close()
    return {
        "obs": np.asarray(out_obs, np.float32),
        "actions": np.clip(np.asarray(out_act, np.float32), -1.0, 1.0),
        "returns": np.concatenate(out_ret).astype(np.float32),
        "episodes": len(errors),
        "mean_abs_error_mm": float(np.mean(errors)),
    }


def clone(
    model,
    data: dict,
    vecnorm=None,
    epochs: int = EPOCHS,
    log_std: float = LOG_STD,
    anneal: bool = False,
) -> dict:
    """Fit ``model``'s policy to the demonstrations (in place).

    Args:
        model: A fresh SB3 PPO model with a Gaussian ``MlpPolicy``.
        data: What :func:`collect` returned.
        vecnorm: The ``VecNormalize`` wrapper of the training env, or None; its observation
            statistics are set from the demonstrations before fitting.
        epochs: Passes over the data.
        log_std: The action noise's log standard deviation afterwards.
        anneal: Lower the learning rate to 0 over the epochs (cosine): the fit ends at a
            minimum of the loss, not wherever the last minibatches left it.

    Returns:
        ``action_mse`` and ``value_mse`` of the last epoch.
    """
    import torch as th

    obs = data["obs"].astype(np.float64)
    if vecnorm is not None:
        vecnorm.obs_rms.mean = obs.mean(axis=0)
        vecnorm.obs_rms.var = obs.var(axis=0)
        vecnorm.obs_rms.count = float(len(obs))
        obs = vecnorm.normalize_obs(obs)
    policy = model.policy
    x = th.as_tensor(obs, dtype=th.float32)
    a = th.as_tensor(data["actions"], dtype=th.float32)
    ret = th.as_tensor(data["returns"], dtype=th.float32).reshape(-1, 1)
    params = [p for name, p in policy.named_parameters() if name != "log_std"]
    opt = th.optim.Adam(params, lr=LEARNING_RATE)
    sched = th.optim.lr_scheduler.CosineAnnealingLR(opt, epochs) if anneal else None
    gen = th.Generator().manual_seed(0)
    policy.set_training_mode(True)
    for _ in range(epochs):
        perm = th.randperm(len(x), generator=gen)
        a_loss = v_loss = 0.0
        for start in range(0, len(x), BATCH):
            idx = perm[start : start + BATCH]
            features = policy.extract_features(x[idx])
            latent_pi, latent_vf = policy.mlp_extractor(features)
            mean = policy.action_net(latent_pi)
            value = policy.value_net(latent_vf)
            la = th.mean((mean - a[idx]) ** 2)
            lv = th.mean((value - ret[idx]) ** 2)
            opt.zero_grad()
            (la + lv).backward()  # separate actor and critic networks: no weighting needed
            opt.step()
            a_loss += la.item() * len(idx)
            v_loss += lv.item() * len(idx)
        if sched is not None:
            sched.step()
    policy.set_training_mode(False)
    with th.no_grad():
        policy.log_std.fill_(log_std)
    return {"action_mse": a_loss / len(x), "value_mse": v_loss / len(x)}


def student_of(model, vecnorm=None):
    """The model's deterministic policy as obs -> actions (raw observations in)."""

    def act(obs):
        o = vecnorm.normalize_obs(obs) if vecnorm is not None else obs
        return model.predict(o, deterministic=True)[0]

    return act


def pretrain(
    model, teacher, venv, vecnorm=None, episodes: int = EPISODES, rounds: int = DAGGER_ROUNDS
) -> dict:
    """Clone the teacher into ``model``: its own episodes, then ``rounds`` DAgger rounds in
    which the student acts and the teacher labels (each a third of ``episodes``), refitting on
    all the data each time.

    Returns:
        Statistics: ``episodes``, ``steps``, ``teacher_mean_abs_error_mm``,
        ``student_mean_abs_error_mm`` (its last DAgger round), ``action_mse``, ``value_mse``.
    """
    gamma = float(model.gamma)
    teacher = ObservedLatch(teacher)
    data = collect(teacher, venv, episodes, gamma)
    stats = {"teacher_mean_abs_error_mm": data["mean_abs_error_mm"]}
    fit = clone(model, data, vecnorm)
    for _ in range(rounds):
        more = collect(
            teacher, venv, max(1, episodes // 3), gamma, student=student_of(model, vecnorm)
        )
        stats["student_mean_abs_error_mm"] = more["mean_abs_error_mm"]
        data = {k: np.concatenate([data[k], more[k]]) for k in ("obs", "actions", "returns")} | {
            "episodes": data["episodes"] + more["episodes"]
        }
        fit = clone(model, data, vecnorm)
    return {"episodes": data["episodes"], "steps": len(data["obs"]), **stats, **fit}
