# PPO hyperparameters for Pour-v0 in rl-baselines3-zoo's format (keyed by env id). Read by
# `pour-gym train` and, unmodified, by
#   python -m rl_zoo3.train --algo ppo --env Pour-v0 --gym-packages pour_gym --conf-file configs/ppo.yml
# Trained on the fast flow liquid; evaluate on either liquid.
Pour-v0:
  policy: "MlpPolicy"
  n_envs: 2
  n_timesteps: !!float 8e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    liquid_model: flow
  n_steps: 1024
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=0.0)"
