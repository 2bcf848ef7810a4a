# PPO hyperparameters for fine-tuning the residual policy (configs/ppo.yml, agents/ppo_residual/) on the
# particle liquid, in rl-baselines3-zoo's format (keyed by env id); the policy it made
# (ppo-particles) is retired (docs/lab/results/ppo_particles/). Read by
#   pour-gym train --config configs/ppo_particles.yml --init agents/ppo_residual/Pour-v1.zip \
#       --backend ray --workers 2 --critic-warmup 6144 --eval-tasks 6 --eval-freq 12288 \
#       --out runs/ppo_particles
# The residual wrapper, the policy and its inputs are the residual policy's, so the run starts
# by acting exactly as it does (agents/training/start.py). What changes is the liquid: on the
# particles the after-flow is not the flow model's, and the offset of the stop is refitted.
# The particle env runs ~10 control steps/s per core, so the rollouts are shorter than the
# flow run's (1024 steps per worker, two workers: ~5 pours an update) and the learning rate
# higher (1e-4): a budget of ~30k steps is ~80 pours. The critic that ships is the flow run's
# cut to the policy's 10 entries; --critic-warmup refits it (with the privileged entries, which
# start at zero weight) before the policy moves.
Pour-v1:
  policy: "agents.training.asymmetric.AsymmetricPolicy"
  n_envs: 2
  n_timesteps: !!float 3e4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: "p-controller-rate:kh=0.3,kv=0.02,search_speed=0.08"
        scale: 0.0
        time_weight: 0.0
        target_offset_mm: 3.0
        privileged: true
  env_kwargs:
    liquid_model: particles
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 1.0
  gae_lambda: 0.99
  learning_rate: !!float 1e-4
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: True
  sde_sample_freq: 256
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-3.0, actor_inputs=10)"
