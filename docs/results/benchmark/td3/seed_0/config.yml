algo: td3
env_id: Pour-v0
hyperparams:
  policy: MlpPolicy
  n_envs: 1
  n_timesteps: 100000.0
  normalize: dict(norm_obs=True, norm_reward=False)
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null
  noise_type: normal
  noise_std: 0.1
  learning_rate: 0.001
  buffer_size: 100000
  batch_size: 256
  learning_starts: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: dict(net_arch=[128, 128])
config_file: configs/benchmark/td3.yml
args:
  timesteps: 30000
  workers: 1
  backend: local
  seed: 0
  liquid_model: flow
  eval_freq: 3000
  critic_warmup: 0
  keep_obs_stats: false
eval_tasks:
- - water
  - small_opening
  - blue
  - 325.0
  - 35.0
  - 0.0
  - 9001
- - milk
  - small_opening
  - text
  - 275.0
  - 45.0
  - 0.0
  - 9002
- - olive_oil
  - wide_opening
  - patterned
  - 425.0
  - 25.0
  - 0.0
  - 9003
- - orange_juice
  - small_opening
  - patterned
  - 475.0
  - 55.0
  - 0.0
  - 9004
- - carbonated_water
  - wide_opening
  - blue
  - 475.0
  - 65.0
  - 0.0
  - 9005
- - milk
  - wide_opening
  - blue
  - 225.0
  - 25.0
  - 0.0
  - 9006
- - water
  - small_opening
  - text
  - 425.0
  - 55.0
  - 0.0
  - 9007
- - milk
  - small_opening
  - patterned
  - 375.0
  - 35.0
  - 0.0
  - 9008
- - water
  - wide_opening
  - patterned
  - 375.0
  - 45.0
  - 0.0
  - 9009
- - olive_oil
  - small_opening
  - text
  - 325.0
  - 55.0
  - 0.0
  - 9010
- - carbonated_water
  - small_opening
  - patterned
  - 475.0
  - 35.0
  - 15.5
  - 9011
- - milk
  - wide_opening
  - text
  - 375.0
  - 45.0
  - 22.5
  - 9012
- - orange_juice
  - wide_opening
  - blue
  - 425.0
  - 65.0
  - 0.0
  - 9013
- - water
  - small_opening
  - blue
  - 475.0
  - 55.0
  - 27.5
  - 9014
- - milk
  - small_opening
  - blue
  - 325.0
  - 25.0
  - 12.5
  - 9015
- - olive_oil
  - wide_opening
  - blue
  - 275.0
  - 35.0
  - 0.0
  - 9016
