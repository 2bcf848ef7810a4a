"""The run's callbacks: the progress bar with its periodic evaluation and checkpoints, and the
critic warm-up that freezes the policy while the value function fits."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from agents.training.folder import plot_learning_curve, save_checkpoint, write_progress
from agents.training.tasks import evaluate_policy_on_tasks


def progress_callback(
    out: Path,
    total: int,
    eval_freq: int,
    liquid_model: str,
    env_kwargs: dict,
    t_offset: float,
    eval_tasks,
    residual: dict | None = None,
    progress: bool = True,
    devices: list | None = None,
):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class Progress(BaseCallback):
        """Progress bar (running success and error), periodic evaluation and checkpoints."""

        def _on_training_start(self) -> None:
            self.t0 = time.perf_counter() - t_offset
            # PPO collects whole rollouts: the run ends at the next multiple of one (an
            # off-policy algorithm at the next step of all its envs).
            chunk = getattr(self.model, "n_steps", 1) * self.training_env.num_envs
            end = -(-total // chunk) * chunk
            self.bar = tqdm(
                total=end,
                initial=self.num_timesteps,
                unit="step",
                desc="train",
                disable=not progress,
            )
            self.recent: list[tuple[float, float]] = []
            self.last_eval = self.num_timesteps

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done:
                    err = abs(info["true_height_mm"] - info["target_height_mm"])
                    self.recent = [*self.recent[-49:], (float(info["is_success"]), err)]
            if self.recent:
                s, e = np.mean(self.recent, axis=0)
                self.bar.set_postfix(success=f"{s:.0%}", abs_err_mm=f"{e:.1f}", refresh=False)
            if self.num_timesteps - self.last_eval >= eval_freq:
                self.last_eval = self.num_timesteps
                self.evaluate()
            return True

        def evaluate(self) -> None:
            vecnorm = self.model.get_vec_normalize_env()
            res = evaluate_policy_on_tasks(
                self.model,
                vecnorm,
                liquid_model,
                env_kwargs,
                eval_tasks,
                residual,
                devices=devices,
            )
            row = {
                "timesteps": self.num_timesteps,
                "wall_s": round(time.perf_counter() - self.t0, 1),
                **res,
            }
            write_progress(out, row)
            save_checkpoint(self.model, out, self.num_timesteps, row["wall_s"])
            plot_learning_curve(out)
            self.bar.write(
                f"eval @ {self.num_timesteps}: abs err "
                f"{res['eval_mean_abs_error_mm']:.2f} mm, spill "
                f"{res['eval_spill_ml']:.2f} ml, success "
                f"{res['eval_success_rate']:.0%}"
            )

        def _on_training_end(self) -> None:
            self.bar.close()

    return Progress()


def actor_parameters(policy):
    """The parameters of the action distribution of an SB3 actor-critic policy."""
    params = [*policy.action_net.parameters(), policy.log_std]
    if not policy.share_features_extractor:
        params += list(policy.pi_features_extractor.parameters())
    params += list(policy.mlp_extractor.policy_net.parameters())
    return params


def critic_warmup(until: int):
    """A callback that freezes the policy's action distribution until ``until`` timesteps.

    Frozen parameters get no gradient, so Adam leaves them as they are while the value
    function fits the returns; the policy (and its exploration noise) is released at the
    first rollout that ends past ``until``.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class CriticWarmup(BaseCallback):
        def _set(self, trainable: bool) -> None:
            for p in actor_parameters(self.model.policy):
                p.requires_grad_(trainable)

        def _on_training_start(self) -> None:
            self._set(self.num_timesteps >= until)

        def _on_rollout_end(self) -> None:
            if self.num_timesteps >= until:
                self._set(True)

        def _on_step(self) -> bool:
            return True

    return CriticWarmup()
