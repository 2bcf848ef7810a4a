# `pour-gym benchmark --configs configs/benchmark_state`'s PPO on the state rung (the
# simulator's true height, rate and liquid in flight, no camera run): configs/trials/
# ppo_state.yml, PPO on the Markov observation (8 actions, the time left), 8 envs in one
# process, gSDE, gamma 0.995. Not searched, not tuned on any held-out or test task.
Pour-v1:
  policy: "MlpPolicy"
  n_envs: 8
  n_timesteps: !!float 2e6
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.995)"
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
    obs_action_history: 8
    obs_time_left: true
    obs_mode: state
    camera: false  # no camera, pipeline or filter run: the same episodes, several times faster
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
