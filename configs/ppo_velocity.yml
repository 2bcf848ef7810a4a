# Stage 1 of a residual policy (configs/ppo_offset.yml is stage 2, configs/ppo.yml stages 3
# and 4): PPO hyperparameters for Pour-v1 in rl-baselines3-zoo's format (keyed by env id),
# read by `pour-gym train --config` and, unmodified, by rl_zoo3.train --conf-file. Trained on
# the fast flow liquid.
#
# A residual policy (agents/residual.py) with one action: the wrist command is
# clip(base + scale x policy, -1, 1) with the paper's controller as the base, so the untrained
# policy pours as the paper's controller and PPO learns the correction (the paper's controller
# over-pours by ~2 mm, which gives PPO a consistent signal to learn from). The paper's
# controller searches again whenever the filtered rate drops below 1 mm/s, so a correction
# that slows it cannot stall the pour short of the target; on the rate cascade, which creeps
# onto the target, exploration did stall it, and PPO learned to pour faster and less precisely
# instead (docs/training.md).
# use_sde: gSDE, a perturbation of the action held for sde_sample_freq steps (~one pour); its
# std at log_std_init -4.5 is ~0.05 of the correction's scale. gamma 1 and gae_lambda 0.99: the
# outcome (the final error) is at the pour's end, 150-350 steps after the choices that make it.
# `pour-gym train --critic-warmup 40000` fits the value function before the policy moves.
Pour-v1:
  policy: "MlpPolicy"
  n_envs: 2
  n_timesteps: !!float 1e6
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: p-controller
        scale: 0.3
        time_weight: 1.0
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
  n_steps: 4096
  batch_size: 256
  n_epochs: 10
  gamma: 1.0
  gae_lambda: 0.99
  learning_rate: !!float 1e-4
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: True
  sde_sample_freq: 256
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-4.5)"
