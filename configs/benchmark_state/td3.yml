# `pour-gym benchmark --configs configs/benchmark_state`'s td3: configs/benchmark/td3.yml
# on the state rung (the simulator's true height, rate and liquid in flight, no camera
# run) with the Markov observation (8 actions, the time left). Not tuned on any
# held-out or test task.
Pour-v1:
  policy: "MlpPolicy"
  n_envs: 1
  n_timesteps: !!float 1e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
    obs_mode: state  # the simulator's true height, rate and liquid in flight
    camera: false  # no camera, pipeline or filter run
    obs_action_history: 8
    obs_time_left: true
  noise_type: "normal"
  noise_std: 0.1
  learning_rate: !!float 1e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[128, 128])"
