# `pour-gym benchmark`'s RecurrentPPO (sb3-contrib: pip install 'pour_gym[contrib]'): an LSTM
# policy on Pour-v1's 9 observations acting on the wrist velocity directly (no controller in
# the loop), from scratch, in rl-baselines3-zoo's format (keyed by env id). Its memory can hold
# what one observation lacks (the sensing delay, the liquid in flight). Read by `pour-gym train
# --algo recurrent_ppo --config configs/benchmark/recurrent_ppo.yml` and, unmodified, by
#   python -m rl_zoo3.train --algo ppo_lstm --env Pour-v1 --gym-packages pour_gym --conf-file configs/benchmark/recurrent_ppo.yml
# configs/benchmark/ppo.yml's settings with a 64-unit LSTM, not tuned on Pour-v1's held-out
# tasks.
Pour-v1:
  policy: "MlpLstmPolicy"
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
  policy_kwargs: "dict(net_arch=[64], lstm_hidden_size=64, log_std_init=-1.0)"
