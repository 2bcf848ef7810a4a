"""``pour-gym train --backend ray``: the env workers as Ray actors, on one machine or a cluster.

:class:`RayVecEnv` is stable-baselines3's :class:`SubprocVecEnv` with its pipes replaced: each
env lives in a Ray actor (one CPU each) that answers the commands of SB3's worker protocol as
its worker loop does (step with its auto-reset and ``terminal_observation``, reset with the
per-env seeds, attributes, env methods), so the vector env means what it means locally and
the same seed gives the same rollouts (``tests/test_train.py``). The learner stays in the
calling process.
"""

from __future__ import annotations

from collections.abc import Callable

from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.vec_env import SubprocVecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnv
from stable_baselines3.common.vec_env.patch_gym import _patch_env


class EnvWorker:
    """One env in a Ray actor, answering the commands of SB3's worker protocol as its worker
    loop (``stable_baselines3.common.vec_env.subproc_vec_env._worker``) does, one per call
    (no thread: a Ray actor's calls run in its one thread)."""

    def __init__(self, env_fn: Callable) -> None:
        self.env = _patch_env(env_fn())

    def call(self, cmd: str, data):
        """The answer to one command (None for ``close``)."""
        env = self.env
        if cmd == "step":
            observation, reward, terminated, truncated, info = env.step(data)
            done = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            reset_info = {}
            if done:
                info["terminal_observation"] = observation
                observation, reset_info = env.reset()
            return observation, reward, done, info, reset_info
        if cmd == "reset":
            maybe_options = {"options": data[1]} if data[1] else {}
            return env.reset(seed=data[0], **maybe_options)
        if cmd == "close":
            env.close()
            return None
        if cmd == "get_spaces":
            return env.observation_space, env.action_space
        if cmd == "env_method":
            return env.get_wrapper_attr(data[0])(*data[1], **data[2])
        if cmd == "get_attr":
            return env.get_wrapper_attr(data)
        if cmd == "has_attr":
            try:
                env.get_wrapper_attr(data)
                return True
            except AttributeError:
                return False
        if cmd == "set_attr":
            return setattr(env, data[0], data[1])
        if cmd == "is_wrapped":
            return is_wrapped(env, data)
        if cmd == "render":
            return env.render()
        raise NotImplementedError(f"`{cmd}` is not implemented in the worker")


class _ActorRemote:
    """The ``Connection`` a :class:`SubprocVecEnv` talks through, sending to an actor: ``send``
    starts a call, ``recv`` waits for its answer."""

    def __init__(self, actor) -> None:
        self._actor = actor
        self._pending = None

    def send(self, msg) -> None:
        self._pending = self._actor.call.remote(*msg)

    def recv(self):
        import ray

        ref, self._pending = self._pending, None
        return ray.get(ref)

    def close(self) -> None:
        pass


class RayVecEnv(SubprocVecEnv):
    """A :class:`SubprocVecEnv` whose workers are Ray actors.

    Args:
        env_fns: One function per env that builds it (as for ``SubprocVecEnv``; given by
            ``make_vec_env``).
        address: A Ray cluster to join (``host:port`` or ``auto``); default: a local Ray with
            one CPU per env, shut down on :meth:`close`.
    """

    def __init__(self, env_fns: list[Callable], address: str | None = None) -> None:
        import ray

        self._own_ray = not ray.is_initialized()
        if self._own_ray:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=len(env_fns), include_dashboard=False, log_to_driver=False)
        worker = ray.remote(num_cpus=1)(EnvWorker)
        self._actors = []
        try:
            self._actors = [worker.remote(fn) for fn in env_fns]
            self.remotes = [_ActorRemote(a) for a in self._actors]
            self.processes = []
            self.waiting = False
            self.closed = False
            # Every actor answers once, so that one whose env fails to build raises here.
            spaces = ray.get([a.call.remote("get_spaces", None) for a in self._actors])
            observation_space, action_space = spaces[0]
        except BaseException:
            self._shutdown()
            raise
        VecEnv.__init__(self, len(env_fns), observation_space, action_space)

    def _shutdown(self) -> None:
        """Kill the actors, and the Ray this env started."""
        import ray

        for a in self._actors:
            ray.kill(a)
        self.closed = True
        if self._own_ray:
            ray.shutdown()

    def close(self) -> None:
        import ray

        if self.closed:
            return
        for remote in self.remotes:
            if remote._pending is not None:
                remote.recv()
        try:
            for remote in self.remotes:
                remote.send(("close", None))
            ray.get([r._pending for r in self.remotes])
        finally:
            self._shutdown()
