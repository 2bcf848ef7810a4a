algo: ppo
env_id: Pour-v0
hyperparams:
  policy: agents.asymmetric.AsymmetricPolicy
  n_envs: 2
  n_timesteps: 30000.0
  normalize: dict(norm_obs=True, norm_reward=False)
  env_wrapper:
  - agents.residual.ResidualAction:
      base: p-controller-rate:kh=0.3,kv=0.02,search_speed=0.08
      scale: 0.0
      time_weight: 0.0
      target_offset_mm: 3.0
      privileged: true
  env_kwargs:
    liquid_model: particles
    initial_cup_height_mm: null
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 1.0
  gae_lambda: 0.99
  learning_rate: 0.0001
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 256
  policy_kwargs: dict(net_arch=[128, 128], log_std_init=-3.0, actor_inputs=10)
config_file: configs/ppo_particles.yml
args:
  timesteps: 30000
  workers: 2
  backend: ray
  seed: 0
  liquid_model: particles
  eval_freq: 12288
  critic_warmup: 6144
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
init: agents/ppo/Pour-v0.zip
