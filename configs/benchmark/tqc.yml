# `pour-gym benchmark`'s TQC (sb3-contrib: pip install 'pour_gym[contrib]'): a plain policy on
# Pour-v1's 9 observations acting on the wrist velocity directly (no controller in the loop),
# from scratch, in rl-baselines3-zoo's format (keyed by env id). Read by `pour-gym train --algo
# tqc --config configs/benchmark/tqc.yml` and, unmodified, by
#   python -m rl_zoo3.train --algo tqc --env Pour-v1 --gym-packages pour_gym --conf-file configs/benchmark/tqc.yml
# SAC's settings (configs/benchmark/sac.yml) with TQC's defaults for its quantile critics, not
# tuned on Pour-v1's held-out tasks.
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
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[128, 128], n_critics=2, n_quantiles=25)"
