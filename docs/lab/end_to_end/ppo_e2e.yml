Pour-v0:
  policy: "MlpPolicy"
  n_envs: 2
  n_timesteps: !!float 3e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null
  n_steps: 4096
  batch_size: 256
  n_epochs: 10
  gamma: 1.0
  gae_lambda: 0.99
  learning_rate: !!float 5e-5
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128])"
