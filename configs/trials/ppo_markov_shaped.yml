# configs/trials/ppo_markov.yml with the training devices: tilted starts decaying to upright
# ones over each env's first 50k steps (the run's first 400k), and the search's potential-based shaping with the
# config's gamma (agents/training/shaping.py). Not searched, not tuned on any test set.
#   pour-gym train --algo ppo --config configs/trials/ppo_markov_shaped.yml --workers 1 --seed S --out runs/...
Pour-v1:
  policy: "MlpPolicy"
  n_envs: 8
  n_timesteps: !!float 2e6
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.995)"
  env_wrapper:
    - agents.training.shaping.TiltedStarts: {max_angle_rad: 1.2, decay_steps: 50000}  # per env: 400k of the run
    - agents.training.shaping.SearchShaping
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
    obs_action_history: 8
    obs_time_left: true
  n_steps: 256  # 8 envs: 2048 steps a rollout
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-2.0)"
