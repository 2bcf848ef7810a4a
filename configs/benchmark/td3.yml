# `pour-gym benchmark`'s TD3 (stable-baselines3): a plain policy on Pour-v1's 9 observations
# acting on the wrist velocity directly (no controller in the loop), from scratch, in
# rl-baselines3-zoo's format (keyed by env id). Read by `pour-gym train --algo td3 --config
# configs/benchmark/td3.yml` and, unmodified, by
#   python -m rl_zoo3.train --algo td3 --env Pour-v1 --gym-packages pour_gym --conf-file configs/benchmark/td3.yml
# SB3's and the zoo's usual continuous-control settings (Gaussian action noise of 0.1, smaller
# networks, for a CPU), not tuned on Pour-v1's held-out tasks.
Pour-v1:
  policy: "MlpPolicy"
  n_envs: 1
  n_timesteps: !!float 1e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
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
