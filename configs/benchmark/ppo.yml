# `pour-gym benchmark`'s PPO (stable-baselines3): a plain policy on Pour-v1's 9 observations
# acting on the wrist velocity directly (no controller in the loop), from scratch, in
# rl-baselines3-zoo's format (keyed by env id). Read by `pour-gym train --algo ppo --config
# configs/benchmark/ppo.yml` and, unmodified, by
#   python -m rl_zoo3.train --algo ppo --env Pour-v1 --gym-packages pour_gym --conf-file configs/benchmark/ppo.yml
# SB3's and the zoo's usual continuous-control settings, not tuned on Pour-v1's held-out tasks.
Pour-v1:
  policy: "MlpPolicy"
  n_envs: 1
  n_timesteps: !!float 1e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
