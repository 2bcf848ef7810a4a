algo: ppo
env_id: Pour-v1
hyperparams:
  policy: MlpPolicy
  n_envs: 8
  n_timesteps: 2000000.0
  normalize: dict(norm_obs=True, norm_reward=True, gamma=0.995)
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null
    obs_action_history: 8
    obs_time_left: true
    obs_mode: state
    camera: false
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: dict(net_arch=[128, 128], log_std_init=-2.0)
config_file: configs/benchmark_state/ppo.yml
args:
  timesteps: 2000000
  n_envs: 8
  workers: 1
  backend: local
  seed: 0
  liquid_model: flow
  eval_freq: 200000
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
