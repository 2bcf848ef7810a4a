# PPO hyperparameters for Pour-v1 in rl-baselines3-zoo's format (keyed by env id): the residual
# policy's stage 2 (configs/ppo.yml is its stages 3 and 4). Read by `pour-gym train` and,
# unmodified, by
#   python -m rl_zoo3.train --algo ppo --env Pour-v1 --gym-packages pour_gym --conf-file configs/ppo_offset.yml
# Trained on the fast flow liquid; evaluate on either liquid.
#
# A residual policy (agents/residual.py) on the paper's controller with two actions: a
# correction of the wrist command, clip(base + scale x action[0], -1, 1), and an offset of the
# controller's target, target_offset_mm x action[1] lower. SB3's near-zero action layer makes
# the untrained policy pour as the paper's controller. The residual policy of that release started from stage 1
# (configs/ppo_velocity.yml: the correction alone) with `pour-gym train --init`, which keeps
# the correction's weights and adds the offset's output near zero (docs/training.md); from
# scratch (as rl-zoo3 trains this file) it learns both, more slowly.
# The offset moves the stop, which the delay of the stop makes too late by an amount the
# observation predicts (the filtered rate, the optical class), almost one for one in the final
# height, and never moves the wrist itself, so it cannot stall a pour.
# use_sde: gSDE, a perturbation of the action held for sde_sample_freq steps (~one pour); at
# log_std_init -3.0 its std is ~0.2 of each action's scale (~0.6 mm of offset) for the new
# offset output (the correction keeps stage 1's ~0.05). gamma 1 and gae_lambda 0.99: the
# outcome (the final error) is at the pour's end, 150-350 steps after the choices that make it.
# lr 5e-5 (stage 1: 1e-4, which made stage 2's checkpoints swing by 0.3 mm on the held-out
# tasks); one worker with rollouts of 8192 steps, the batch of stage 1's two workers.
Pour-v1:
  policy: "MlpPolicy"
  n_envs: 1
  n_timesteps: !!float 3e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: p-controller
        scale: 0.3
        time_weight: 1.0
        target_offset_mm: 3.0
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
  n_steps: 8192
  batch_size: 256
  n_epochs: 10
  gamma: 1.0
  gae_lambda: 0.99
  learning_rate: !!float 5e-5
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: True
  sde_sample_freq: 256
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-3.0)"
