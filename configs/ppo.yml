# PPO hyperparameters for Pour-v1 in rl-baselines3-zoo's format (keyed by env id): the residual
# policy (--agent ppo-residual, agents/ppo_residual/), trained in one run from scratch. Read by `pour-gym train` and, unmodified, by
#   python -m rl_zoo3.train --algo ppo --env Pour-v1 --gym-packages pour_gym --conf-file configs/ppo.yml
# Trained on the fast flow liquid; evaluate on either liquid.
#
# A residual policy (agents/residual.py) whose one action is an offset of its base controller's
# target (target_offset_mm x action lower; scale 0: the wrist command is the base's own, so
# nothing the policy does can stall or hurry a pour). The base is our rate cascade with the
# paper's slow search (0.08 of the wrist's top speed until liquid is seen, the paper's
# controller's tuned value, where the cascade's own default is 0.15): the cascade creeps onto
# the target and over-pours by a consistent few tenths of a mm, and the offset learns to stop
# it that much earlier. time_weight 0: the time term of the reward is left out (the offset
# only moves the stop; with the term, PPO is paid to stop early).
#
# The critic is asymmetric (agents/training/asymmetric.py): the residual wrapper appends the
# simulation's state (the true remaining height and its rate, the liquid in flight, the
# bottle's volume, which liquid, bottle and cup) after the policy's 10 entries, and
# AsymmetricPolicy zeroes those entries before its actor's layers, so only the critic sees
# them. The policy that ships is the actor alone on the 10 entries
# (`python -m agents.training.export RUN/best_model.zip agents/ppo_residual/Pour-v1`).
# use_sde: gSDE, a perturbation of the action held for sde_sample_freq steps (~one pour).
# gamma 1 and gae_lambda 0.99: the outcome (the final error) is at the pour's end, 150-350 steps
# after the choices that make it. lr 5e-5, one worker with rollouts of 8192 steps.
# The previous release's policy (on the paper's controller, a correction and an offset, four
# stages): configs/ppo_velocity.yml, configs/ppo_offset.yml and `git show ada038a:configs/ppo.yml`.
Pour-v1:
  policy: "agents.training.asymmetric.AsymmetricPolicy"
  n_envs: 1
  n_timesteps: !!float 3e5
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: "p-controller-rate:kh=0.3,kv=0.02,search_speed=0.08"
        scale: 0.0
        time_weight: 0.0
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
