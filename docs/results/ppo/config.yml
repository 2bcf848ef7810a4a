algo: ppo
env_id: Pour-v0
hyperparams:
  policy: MlpPolicy
  n_envs: 2
  n_timesteps: 400000.0
  normalize: dict(norm_obs=True, norm_reward=False)
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null
  n_steps: 2048
  batch_size: 128
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 3.0e-05
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=[128, 128], log_std_init=0.0)
config_file: configs/ppo.yml
args:
  timesteps: 200000
  workers: 2
  seed: 0
  liquid_model: flow
  eval_freq: 20000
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
pretrain:
  teacher: p-controller-rate
  epochs: 300
  dagger_rounds: 2
  log_std: -3.0
  episodes: 500
  steps: 132558
  teacher_mean_abs_error_mm: 2.02851
  student_mean_abs_error_mm: 2.35586
  action_mse: 0.00134
  value_mse: 6.56828
