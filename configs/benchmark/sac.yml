# `pour-gym benchmark`'s SAC (stable-baselines3): a plain policy on Pour-v1's 9 observations
# acting on the wrist velocity directly (no controller in the loop), from scratch, in
# rl-baselines3-zoo's format (keyed by env id). Read by `pour-gym train --algo sac --config
# configs/benchmark/sac.yml` and, unmodified, by
#   python -m rl_zoo3.train --algo sac --env Pour-v1 --gym-packages pour_gym --conf-file configs/benchmark/sac.yml
# SB3's and the zoo's usual continuous-control settings (smaller networks, for a CPU), not
# tuned on Pour-v1's held-out tasks. learning_starts 256: about one random pour first.
Pour-v1:
  policy: "MlpPolicy"
  n_envs: 1
  n_timesteps: !!float 1e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: "auto"
  policy_kwargs: "dict(net_arch=[128, 128])"
