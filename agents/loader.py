"""Agents by name: what ``pour-gym evaluate --agent SPEC`` (and ``record``) accept.

Specs:

* ``p-controller[:key=value,...]``: the paper's controller
  (:class:`~agents.p_controller.PController`), options override its gains;
* ``p-controller-rate[:key=value,...]``: our rate cascade
  (:class:`~agents.p_controller.RateController`);
* ``p-controller-lead[:key=value,...]``: our anticipating rate cascade
  (:class:`~agents.p_controller.LeadController`);
* ``ppo``: the shipped end-to-end policy (``agents/ppo/Pour-v1.zip`` with its normalisation
  statistics): a PPO ``MlpPolicy`` on the last 2 s of observations, acting on the wrist, no
  controller inside, ``dagger``'s student updated by PPO under randomised physics
  (``configs/ppo_dagger_ft.yml``);
* ``dagger``: the distilled student it started from (``agents/dagger/``,
  :mod:`agents.training.distill`: imitation of a privileged teacher, no PPO update);
* ``ppo-residual``: the shipped residual policy (``agents/ppo_residual/``): its one action is an
  offset of the rate cascade's target;
* ``ppo:PATH``: any stable-baselines3 PPO zip, or a run folder: its chosen checkpoint
  ``best_model.zip`` where there is one (``pour-gym train``, ``distill``, rl-zoo3), else its
  ``model.zip`` or rl-zoo3's ``Pour-v1.zip``, with the statistics beside it (or rl-zoo3's
  ``Pour-v1/vecnormalize.pkl``);
* ``sac:PATH``, ``td3:PATH``, ``tqc:PATH``, ``recurrent_ppo:PATH``: a policy of that algorithm
  (``pour-gym train --algo``; the last two need sb3-contrib), found as for ``ppo:PATH``.

Every agent has the call shape of a stable-baselines3 model:
``action, state = agent.predict(obs, state=None, episode_start=None, deterministic=True)``.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from agents.memory import HistoryAgent, frames_of
from agents.training.config import ALGOS as POLICY_ALGOS  # the algorithms of ALGO:PATH
from pour_gym.env import OBS_SPEC, obs_spec

_HERE = Path(__file__).resolve().parent
#: The env ids whose rl-zoo3 runs the loader reads (the current first; a v0 run's files are named
#: after it).
ENV_IDS = ("Pour-v1", "Pour-v0")
#: The shipped end-to-end policy (PPO's updates on :data:`SHIPPED_DAGGER`).
SHIPPED_PPO = _HERE / "ppo" / "Pour-v1.zip"
#: The distilled end-to-end policy (:mod:`agents.training.distill`, no PPO update).
SHIPPED_DAGGER = _HERE / "dagger" / "Pour-v1.zip"
#: The shipped residual policy (its one action: an offset of the rate cascade's target).
SHIPPED_RESIDUAL = _HERE / "ppo_residual" / "Pour-v1.zip"
#: The shipped policies by name.
SHIPPED = {
    "ppo": SHIPPED_PPO,
    "dagger": SHIPPED_DAGGER,
    "ppo-residual": SHIPPED_RESIDUAL,
}
AGENTS = (
    "p-controller",
    "p-controller-rate",
    "p-controller-lead",
    *SHIPPED,
    *(f"{a}:PATH" for a in POLICY_ALGOS),
)


class SB3Agent:
    """A stable-baselines3 model with the observation normalisation it was trained with.

    Args:
        model: The loaded model.
        vecnormalize: The ``VecNormalize`` statistics saved beside it, or None.
    """

    def __init__(self, model, vecnormalize=None, env_kwargs: dict | None = None) -> None:
        self.model = model
        self.vecnormalize = vecnormalize
        #: The ``Pour-v1`` observation options the policy was trained with (its run's
        #: config): the env it acts in must be made with them.
        self.env_kwargs = dict(env_kwargs or {})
        self._actor = _numpy_actor(model)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, np.float32)
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(obs)
        if deterministic and self._actor is not None and not isinstance(obs, dict):
            return self._actor(obs), state
        return self.model.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )


def _numpy_actor(model):
    """The deterministic action of an MLP actor-critic policy as a numpy function (the same
    layers and the clipping of ``model.predict``, ~50x faster per call than a torch forward for
    one observation); None for any other policy, which then goes through ``model.predict``."""
    try:
        from gymnasium import spaces
        from stable_baselines3.common.policies import ActorCriticPolicy
        from stable_baselines3.common.torch_layers import FlattenExtractor
        from torch import nn
    except ImportError:
        return None
    pol = model.policy
    box = model.action_space
    if not (
        isinstance(pol, ActorCriticPolicy)
        and isinstance(pol.pi_features_extractor, FlattenExtractor)
        and isinstance(box, spaces.Box)
        and isinstance(model.observation_space, spaces.Box)
        and not pol.squash_output
        and isinstance(pol.action_net, nn.Linear)
        and not hasattr(pol, "lstm_actor")  # a recurrent policy's action needs its memory
    ):
        return None
    acts = {nn.Tanh: np.tanh, nn.ReLU: lambda x: np.maximum(x, 0.0)}
    layers = []
    for m in [*pol.mlp_extractor.policy_net, pol.action_net]:
        if isinstance(m, nn.Linear):
            w = m.weight.detach().cpu().numpy().astype(np.float32).T
            b = m.bias.detach().cpu().numpy().astype(np.float32)
            layers.append(lambda x, w=w, b=b: x @ w + b)
        elif type(m) in acts:
            layers.append(acts[type(m)])
        else:
            return None
    low, high = box.low, box.high
    n_obs = model.observation_space.shape[0]

    def act(obs: np.ndarray) -> np.ndarray:
        x = obs.reshape(-1, n_obs).astype(np.float32)
        for f in layers:
            x = f(x)
        x = np.clip(x.reshape(-1, *box.shape), low, high)
        return x[0] if obs.ndim == 1 else x

    return act


def _find_model(path: Path) -> tuple[Path, Path | None]:
    """The model zip and its VecNormalize statistics (or None) for a zip or a run folder."""
    if path.is_dir():
        # The run's chosen checkpoint first (a run folder's best_model.zip), then its last
        # model (ours, rl-zoo3's), then any zip.
        cands = [path / "best_model.zip", path / "model.zip"]
        cands += [path / f"{env_id}.zip" for env_id in ENV_IDS]
        cands += sorted(path.glob("*.zip"))
        zips = [c for c in cands if c.is_file()]
        if not zips:
            raise FileNotFoundError(
                f"no model zip in {path} (looked for best_model.zip, model.zip, Pour-v1.zip)"
            )
        model = zips[0]
    elif path.is_file():
        model = path
    else:
        raise FileNotFoundError(f"agent file {path} not found")
    folder = model.parent
    stats = [
        folder / (model.stem + ".vecnormalize.pkl"),
        folder / "vecnormalize.pkl",
        *(folder / env_id / "vecnormalize.pkl" for env_id in ENV_IDS),
    ]
    return model, next((s for s in stats if s.is_file()), None)


def load_model(path: str | Path, algo: str = "ppo"):
    """The stable-baselines3 model of a zip (or a run folder holding one) of algorithm ``algo``
    (:data:`POLICY_ALGOS`), its ``VecNormalize`` statistics (not updating; None if there are
    none) and the zip's path.

    Raises:
        FileNotFoundError: if there is no such file or no zip in the folder.
        ValueError: if the file is not a stable-baselines3 model of ``algo``.
    """
    from agents.training.config import algo_class

    cls = algo_class(algo)
    model_path, stats_path = _find_model(Path(path))
    try:
        model = cls.load(model_path, device="cpu")
    except Exception as err:  # SB3 raises several kinds on a file that is no model zip
        raise ValueError(
            f"{model_path} is not a stable-baselines3 {cls.__name__} zip ({err})"
        ) from None
    vecnorm = None
    if stats_path is not None:
        with open(stats_path, "rb") as fh:
            vecnorm = pickle.load(fh)
        vecnorm.training = False
    return model, vecnorm, model_path


def load_sb3(path: str | Path, whole: bool = False, algo: str = "ppo") -> SB3Agent:
    """Load a stable-baselines3 zip of ``algo`` (or a run folder holding one) with its
    statistics.

    A policy trained with the asymmetric critic (:mod:`agents.training.asymmetric`) loads as its
    actor alone, on the policy's own observation; with ``whole`` as the trained model (its critic
    and the privileged inputs kept: a start for training, not an agent to act with).

    Raises:
        FileNotFoundError: if there is no such file or no zip in the folder.
        ValueError: if the file is not a stable-baselines3 model.
    """
    model, vecnorm, model_path = load_model(path, algo)
    n_in = getattr(model.policy, "actor_inputs", None)
    if n_in is not None and not whole:
        from agents.training.asymmetric import export_actor

        model, vecnorm = export_actor(model, vecnorm)
    n_obs = len(OBS_SPEC)
    shape = (n_in,) if n_in is not None else getattr(model.observation_space, "shape", None)
    options = run_obs_options(model_path)
    if options:
        want = (len(obs_spec(**{k: v for k, v in options.items() if k in OBS_OPTIONS})),)
        if shape != want:
            raise ValueError(
                f"{model_path}: observations of shape {shape}, but its run's options "
                f"{options} give {want}"
            )
        return SB3Agent(model, vecnorm, options)
    agent = SB3Agent(model, vecnorm)
    if shape == (n_obs + 1,):
        return _residual(agent, model_path)
    frames = frames_of(shape[0]) if shape is not None and len(shape) == 1 else None
    if frames is not None:
        return HistoryAgent(agent, frames)
    if shape is not None and shape != (n_obs,):
        raise ValueError(
            f"{model_path}: observations of shape {shape}; Pour-v1 policies take ({n_obs},), "
            f"the last k of them (k x {n_obs},) or, residual on a baseline, ({n_obs + 1},)"
        )
    return agent


#: The env arguments that shape a policy's observation (:func:`pour_gym.env.obs_spec`).
OBS_OPTIONS = ("obs_mode", "obs_action_history", "obs_time_left")


def run_obs_options(model_path: Path) -> dict:
    """The observation options of the run a zip belongs to: its ``config.yml`` (``pour-gym
    train``: beside the zip, or above its ``checkpoints/``), the env_kwargs in ``OBS_OPTIONS``
    (with ``time_limit_steps``, which ``time_left`` counts down); {} when there is no such file
    or it sets none."""
    import yaml

    for folder in (model_path.parent, model_path.parent.parent):
        cfg = folder / "config.yml"
        if cfg.is_file():
            used = yaml.safe_load(cfg.read_text()) or {}
            kw = ((used.get("hyperparams") or {}).get("env_kwargs")) or {}
            found = {k: kw[k] for k in OBS_OPTIONS if k in kw}
            if found and "time_limit_steps" in kw:
                found["time_limit_steps"] = kw["time_limit_steps"]
            return found
    return {}


def _residual_file(model_path: Path) -> Path | None:
    """The file naming a residual policy's base: ``residual.json`` beside its zip (or in its
    folder's parent), else an rl-zoo3 log folder's saved config; None if neither exists."""
    folder = model_path.parent
    cands = [
        folder / f"{model_path.stem}.residual.json",
        folder / "residual.json",
        folder.parent / "residual.json",
        # An rl-zoo3 log folder's saved hyperparameters.
        *(folder / env_id / "config.yml" for env_id in ENV_IDS),
    ]
    return next((c for c in cands if c.is_file()), None)


def _residual_kwargs(model_path: Path) -> dict:
    """The :class:`agents.residual.ResidualAction` kwargs a residual policy was trained with:
    from ``residual.json`` beside its zip (or its folder's parent), or an rl-zoo3 log folder's
    saved config.

    Raises:
        ValueError: if neither names them.
    """
    import json

    found = _residual_file(model_path)
    zoo = found if found is not None and found.suffix == ".yml" else None
    if found is not None and zoo is None:
        return json.loads(found.read_text())
    if zoo is not None:
        import yaml

        from agents.residual import wrapper_spec

        # rl-zoo3 writes an OrderedDict with yaml.dump and reads it back the same way.
        spec = wrapper_spec(dict(yaml.load(zoo.read_text(), Loader=yaml.UnsafeLoader)))
        if spec is None:
            raise ValueError(f"{model_path}: 10 observations but {zoo} names no env_wrapper")
        return spec[1]
    raise ValueError(
        f"{model_path} is a residual policy (10 observations) but no residual.json "
        f"(its baseline and scale) lies beside it"
    )


def _residual(agent: SB3Agent, model_path: Path):
    """A residual policy (observations of 10) with the baseline named beside it."""
    from agents.residual import ResidualAgent

    kw = _residual_kwargs(model_path)
    return ResidualAgent(
        agent,
        kw.get("base", "p-controller-rate"),
        kw.get("scale", 0.3),
        kw.get("target_offset_mm", 0.0),
    )


def _is_policy(name: str, opts: str) -> bool:
    """A spec's name and options name a policy: a shipped one (no options) or ``ALGO:PATH``."""
    return (name in SHIPPED and not opts) or (name in POLICY_ALGOS and bool(opts))


def load_agent(spec: str):
    """An agent from its spec (see the module docstring).

    Raises:
        ValueError: on an unknown agent or option, naming the valid ones.
        FileNotFoundError: if a PPO path does not exist.
    """
    from agents.p_controller import CONTROLLERS, controller

    name, _, opts = spec.partition(":")
    if name in CONTROLLERS:
        return controller(spec)
    if _is_policy(name, opts):
        return load_sb3(opts or SHIPPED[name], algo=name if opts else "ppo")
    raise ValueError(f"unknown agent {spec!r}; valid: {', '.join(AGENTS)}")


def agent_files(spec: str) -> list[Path]:
    """The files an agent's behaviour is read from: a controller's tuned gains
    (``agents/p_controller.yml``, where it exists), a policy's zip, its observation statistics
    and the file naming its base controller (a residual policy's), with the base's own files.

    Raises:
        ValueError: on an unknown agent, naming the valid ones.
        FileNotFoundError: if a PPO path does not exist.
    """
    from agents.p_controller import CONTROLLERS, TUNED_FILE

    name, _, opts = spec.partition(":")
    if name in CONTROLLERS:
        return [TUNED_FILE] if TUNED_FILE.exists() else []
    if not _is_policy(name, opts):
        raise ValueError(f"unknown agent {spec!r}; valid: {', '.join(AGENTS)}")
    model, stats = _find_model(Path(opts) if opts else SHIPPED[name])
    residual = _residual_file(model)
    files = [model, *([stats] if stats is not None else [])]
    if residual is None:
        return files
    # A residual policy's base is a controller: its tuned gains belong to the agent too.
    return [*files, residual, *agent_files("p-controller")]


def agent_sha1(spec: str) -> str:
    """A SHA-1 over the contents of :func:`agent_files` (by file name and bytes, in order): two
    agents under one spec with other weights, statistics or gains differ in it."""
    import hashlib

    digest = hashlib.sha1()
    for path in agent_files(spec):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()
