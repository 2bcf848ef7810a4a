"""An asymmetric actor-critic: the critic sees the simulation's state, the policy does not.

PPO's advantages are the critic's error: where the critic sees only the noisy observation (a
filtered height that lags the true one, a transparent liquid seen centimetres deep or not at
all, no cup or viscosity), much of an episode's return is unexplained noise to it, and the
policy gradient follows that noise. Training with a critic that sees the true state
(privileged information, available in simulation) takes it out of the advantages, while the
policy still acts on what the robot knows.

:class:`agents.residual.ResidualAction` with ``privileged=True`` appends
:data:`agents.training.privileged.PRIVILEGED` and a one-hot of the liquid, bottle and cup to the
observation (after the policy's own entries); :class:`AsymmetricPolicy` multiplies those
entries by zero before its actor's layers, so the policy's action cannot depend on them (their
weights get no gradient). :func:`export_actor` turns a trained model into a plain ``MlpPolicy``
PPO zip on the policy's own observation (the first-layer weights of the privileged entries
dropped, the normalisation statistics cut to match): the policy that ships and that ``pour-gym
evaluate --agent ppo:PATH`` replays never takes the true state as input
(:mod:`agents.training.export` writes it to files).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.torch_layers import FlattenExtractor


class _MaskedFlatten(FlattenExtractor):
    """The flattened observation with every entry from ``actor_inputs`` on set to 0."""

    def __init__(self, observation_space, actor_inputs: int) -> None:
        super().__init__(observation_space)
        mask = th.zeros(self.features_dim)
        mask[:actor_inputs] = 1.0
        self.register_buffer("mask", mask, persistent=False)

    def forward(self, observations):
        return super().forward(observations) * self.mask


class AsymmetricPolicy(ActorCriticPolicy):
    """SB3's MLP actor-critic whose actor sees only the first ``actor_inputs`` entries.

    Args:
        actor_inputs: Entries of the observation the actor takes (the rest are the critic's
            alone).
        *args, **kwargs: As :class:`stable_baselines3.common.policies.ActorCriticPolicy`
            (``share_features_extractor`` is always False).
    """

    def __init__(self, *args, actor_inputs: int, **kwargs) -> None:
        kwargs["share_features_extractor"] = False
        self.actor_inputs = int(actor_inputs)
        super().__init__(*args, **kwargs)
        self.pi_features_extractor = _MaskedFlatten(self.observation_space, self.actor_inputs)
        self.features_extractor = self.pi_features_extractor

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "actor_inputs": self.actor_inputs}


def is_asymmetric(model) -> bool:
    """Whether an SB3 model's policy is an :class:`AsymmetricPolicy`."""
    return isinstance(model.policy, AsymmetricPolicy)


def export_actor(model, vecnorm=None):
    """A plain ``MlpPolicy`` PPO on the actor's own observation, acting as ``model`` does.

    Args:
        model: A PPO model with an :class:`AsymmetricPolicy`.
        vecnorm: Its ``VecNormalize`` (or None).

    Returns:
        ``(ppo, vecnorm)``: the new model (its critic's first layer cut to the same entries:
        a value estimate without the privileged state, not trained as such) and a copy of
        the statistics cut to the actor's entries (or None).
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    n = model.policy.actor_inputs
    full = model.observation_space
    obs_space = spaces.Box(full.low[:n], full.high[:n], dtype=np.float32)

    class _Spaces(gym.Env):
        observation_space, action_space = obs_space, model.action_space

    kwargs = {k: v for k, v in model.policy_kwargs.items() if k != "actor_inputs"}
    kwargs.pop("share_features_extractor", None)
    ppo = PPO(
        "MlpPolicy",
        DummyVecEnv([_Spaces]),
        device="cpu",
        policy_kwargs=kwargs,
        use_sde=model.use_sde,
        n_steps=model.n_steps,
        batch_size=model.batch_size,
        gamma=model.gamma,
    )
    theirs = model.policy.state_dict()
    mine = ppo.policy.state_dict()
    for key in mine:
        value = theirs[key]
        if value.shape != mine[key].shape and key.endswith("0.weight"):
            value = value[:, :n]  # the first layer: drop the privileged inputs' columns
        mine[key] = value.clone()
    ppo.policy.load_state_dict(mine)
    ppo.num_timesteps = model.num_timesteps  # the checkpoint's: which point of the run it is
    ppo._n_updates = model._n_updates  # what trained it: the PPO updates the actor had
    out_norm = None
    if vecnorm is not None:
        # Fresh statistics on the actor's entries (an unpickled VecNormalize has no env, and
        # cannot be pickled again as it is).
        out_norm = VecNormalize(
            DummyVecEnv([_Spaces]),
            training=False,
            norm_obs=vecnorm.norm_obs,
            norm_reward=vecnorm.norm_reward,
            clip_obs=vecnorm.clip_obs,
            clip_reward=vecnorm.clip_reward,
            gamma=vecnorm.gamma,
            epsilon=vecnorm.epsilon,
        )
        rms = RunningMeanStd(shape=(n,))
        rms.mean, rms.var = vecnorm.obs_rms.mean[:n].copy(), vecnorm.obs_rms.var[:n].copy()
        rms.count = vecnorm.obs_rms.count
        out_norm.obs_rms, out_norm.ret_rms = rms, vecnorm.ret_rms
    return ppo, out_norm
