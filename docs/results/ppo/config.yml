algo: ppo
env_id: Pour-v0
hyperparams:
  policy: MlpPolicy
  n_envs: 2
  n_timesteps: 800000.0
  normalize: dict(norm_obs=True, norm_reward=False)
  env_kwargs:
    liquid_model: flow
  n_steps: 1024
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=0.0)
config_file: configs/ppo.yml
args:
  timesteps: 800000
  workers: 2
  seed: 0
  liquid_model: flow
  eval_freq: 80000
eval_tasks:
- - water
  - small_opening
  - blue
  - 325.0
  - 35.0
  - 9001
- - milk
  - small_opening
  - text
  - 275.0
  - 45.0
  - 9002
- - olive_oil
  - wide_opening
  - patterned
  - 425.0
  - 25.0
  - 9003
- - orange_juice
  - small_opening
  - patterned
  - 475.0
  - 55.0
  - 9004
- - carbonated_water
  - wide_opening
  - blue
  - 475.0
  - 65.0
  - 9005
- - milk
  - wide_opening
  - blue
  - 225.0
  - 25.0
  - 9006
- - water
  - small_opening
  - text
  - 425.0
  - 55.0
  - 9007
- - milk
  - small_opening
  - patterned
  - 375.0
  - 35.0
  - 9008
