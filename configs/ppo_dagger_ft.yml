# PPO's own updates on the distilled end-to-end policy (agents/dagger: the DAgger student on the
# last 20 observations), under randomised physics: the policy that ships as `--agent ppo`.
# The actor keeps the student's input (FrameHistory: 20 frames of the env's 9 entries, 180); the
# critic alone also sees the simulation's state (PrivilegedEntries, 14 more, AsymmetricPolicy
# masks them from the actor). A critic warm-up (the actor frozen) comes first, then a small
# learning rate and a KL target keep the updates near the student. rl-zoo3's format, keyed by env
# id; the student's observation statistics are kept (--keep-obs-stats):
#   pour-gym train --algo ppo --config configs/ppo_dagger_ft.yml --init agents/dagger \
#       --keep-obs-stats --critic-warmup 200000 --workers 1 --seed 0 --out runs/ppo_ft
#   python -m agents.training.export runs/ppo_ft/best_model.zip agents/ppo/Pour-v1
Pour-v1:
  policy: "agents.training.asymmetric.AsymmetricPolicy"
  n_envs: 8
  n_timesteps: !!float 1.2e6
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.995)"
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
    randomize: true
  env_wrapper:
    - agents.memory.FrameHistory: {frames: 20}
    - agents.training.shaping.PrivilegedEntries
  n_steps: 1024  # 8 envs: 8192 steps a rollout (the advantages of many pours per update)
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-5
  clip_range: 0.1
  target_kl: 0.01
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-3.0, actor_inputs=180)"
