# PPO hyperparameters for Pour-v0 in rl-baselines3-zoo's format (keyed by env id). Read by
# `pour-gym train` and, unmodified, by
#   python -m rl_zoo3.train --algo ppo --env Pour-v0 --gym-packages pour_gym --conf-file configs/ppo.yml
# Trained on the fast flow liquid; evaluate on either liquid. The small learning rate and
# target_kl are for fine-tuning a pretrained policy (`pour-gym train --pretrain p-controller-rate`,
# which also sets the action noise to exp(-3)); log_std_init is what a run from scratch uses.
# gamma 0.995: a pour lasts 150-300 steps; at 0.99 its end (the error) is discounted to
# 0.05-0.2 from its start and PPO learned to pour fast rather than to the target (held-out
# error 0.9 -> 2.6 mm in 160k steps); at 0.999 the time term hardly pushes the bottle back
# upright (held-out success stayed at 25-31 %).
Pour-v0:
  policy: "MlpPolicy"
  n_envs: 2
  n_timesteps: !!float 4e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
  n_steps: 2048
  batch_size: 128
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-5
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=0.0)"
