# PPO hyperparameters for Pour-v0 in rl-baselines3-zoo's format (keyed by env id): the shipped
# policy's stages 3 and 4. Read by `pour-gym train` and, unmodified, by
#   python -m rl_zoo3.train --algo ppo --env Pour-v0 --gym-packages pour_gym --conf-file configs/ppo.yml
# Trained on the fast flow liquid; evaluate on either liquid.
#
# configs/ppo_offset.yml (stage 2) with an asymmetric critic (agents/asymmetric.py): the
# residual wrapper appends the simulation's state (the true remaining height and its rate, the
# liquid in flight, the bottle's volume, which liquid, bottle and cup) after the policy's 10
# entries, and AsymmetricPolicy zeroes those entries before its actor's layers, so only the
# critic sees them; PPO's advantages lose the part of the return the noisy observation cannot
# explain. The policy that ships is the actor alone on the 10 entries
# (`python -m agents.export RUN/best_model.zip agents/ppo/Pour-v0`).
#
# A residual policy (agents/residual.py) on the paper's controller with two actions: a
# correction of the wrist command, clip(base + scale x action[0], -1, 1), and an offset of the
# controller's target, target_offset_mm x action[1] lower. The shipped policy's stages 3 and 4
# start from the previous stage's best checkpoint (`pour-gym train --init ... --keep-obs-stats`:
# its observation statistics fixed; stage 3 from stage 2's plain policy, whose critic gets the
# new inputs at zero weight and 40k steps of warm-up); from scratch (as rl-zoo3 trains this file)
# it learns all of it, more slowly.
# use_sde: gSDE, a perturbation of the action held for sde_sample_freq steps (~one pour).
# gamma 1 and gae_lambda 0.99: the outcome (the final error) is at the pour's end, 150-350 steps
# after the choices that make it. lr 5e-5, one worker with rollouts of 8192 steps.
Pour-v0:
  policy: "agents.asymmetric.AsymmetricPolicy"
  n_envs: 1
  n_timesteps: !!float 3e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: p-controller
        scale: 0.3
        time_weight: 1.0
        target_offset_mm: 3.0
        privileged: true
  env_kwargs:
    liquid_model: flow
    initial_cup_height_mm: null  # drawn: empty, or 10-30 mm half the time
  n_steps: 8192
  batch_size: 256
  n_epochs: 10
  gamma: 1.0
  gae_lambda: 0.99
  learning_rate: !!float 5e-5
  target_kl: 0.02
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: True
  sde_sample_freq: 256
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-3.0, actor_inputs=10)"
