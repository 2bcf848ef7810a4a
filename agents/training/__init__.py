"""``pour-gym train``: PPO, SAC, TD3 (stable-baselines3), TQC or RecurrentPPO (sb3-contrib) on
Pour-v1, with the hyperparameters of an rl-baselines3-zoo file (``configs/benchmark/ALGO.yml``,
each algorithm on the wrist from scratch, the default; ``configs/ppo.yml``, the residual
policy's, ``--agent ppo-residual``),
the one source for ``pour-gym train`` and rl-zoo3 both.

The run folder gets ``model.zip`` (and ``vecnormalize.pkl`` when the config normalises),
``config.yml`` (the hyperparameters and arguments used), ``command.txt``, ``progress.csv`` (per
evaluation: timesteps, wall time, mean abs height error mm, spill ml, success rate on the
held-out tasks), ``learning_curve.png``, ``checkpoints/`` and ``best_model.zip`` (with its
statistics: the checkpoint of the lowest held-out error within one pour of the highest
held-out success, :func:`~agents.training.folder.best_checkpoint`). ``--resume`` continues
from the latest checkpoint.

The periodic evaluation runs the deterministic policy on
:data:`~agents.training.tasks.EVAL_TASKS` (``--eval-tasks N``: those and more drawn from the
env's distribution, :func:`~agents.training.tasks.heldout_tasks`): volumes and targets between
the paper's grid values (so neither the grid nor the P-controller's tuning pours), over all
cups, both bottles and all liquids, empty and pre-filled cups.

Modules: :mod:`~agents.training.config` (the hyperparameter file), :mod:`~agents.training.spec`
(the run's arguments checked), :mod:`~agents.training.tasks` (the held-out tasks, the vector
env, the evaluation), :mod:`~agents.training.start` (``--init`` and ``--pretrain``),
:mod:`~agents.training.callbacks` (progress, evaluation, critic warm-up),
:mod:`~agents.training.folder` (the run folder) and :mod:`~agents.training.run` (``train()``)."""

from agents.training.callbacks import actor_parameters
from agents.training.config import ALGOS, ENV_ID, algo_kwargs, load_config, policy_of
from agents.training.folder import RESIDUAL_FILE, best_checkpoint
from agents.training.run import train
from agents.training.tasks import EVAL_TASKS, evaluate_policy_on_tasks, heldout_tasks, make_env

__all__ = [
    "ALGOS",
    "ENV_ID",
    "EVAL_TASKS",
    "RESIDUAL_FILE",
    "actor_parameters",
    "algo_kwargs",
    "best_checkpoint",
    "evaluate_policy_on_tasks",
    "heldout_tasks",
    "load_config",
    "make_env",
    "policy_of",
    "train",
]
