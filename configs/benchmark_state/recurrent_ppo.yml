# `pour-gym benchmark --configs configs/benchmark_state`'s recurrent_ppo: configs/benchmark/recurrent_ppo.yml
# on the state rung (the simulator's true height, rate and liquid in flight, no camera
# run) with the Markov observation (8 actions, the time left). Not tuned on any
# held-out or test task.
Pour-v1:
  policy: "MlpLstmPolicy"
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
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64], lstm_hidden_size=64, log_std_init=-1.0)"
