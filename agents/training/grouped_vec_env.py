"""Several envs in each of a few processes: the policy batched over all of them in this one.

:class:`GroupedSubprocVecEnv` is stable-baselines3's :class:`SubprocVecEnv` with a group of
envs per process instead of one: each worker runs its group as a :class:`DummyVecEnv` (its envs
stepped one after the other, reset when done, as SB3 does), and this process sends each worker
its slice of the actions and stacks what they return. On 2 cores, 8 envs in 2 processes keep
both cores stepping envs while the policy's forward passes and updates stay in one process;
one env per process (``SubprocVecEnv``) pays a pipe round trip per env and step, all envs in
one process (``DummyVecEnv``) leaves the second core idle.

The envs, their seeds (``seed + i`` for env ``i``, as ``make_vec_env`` gives them) and what
each returns are those of a ``DummyVecEnv`` over the same functions (``tests/test_training.py``
steps both).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper


def _worker(remote, parent_remote, fns: CloudpickleWrapper) -> None:
    parent_remote.close()
    venv = DummyVecEnv(fns.var)
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                venv.step_async(data)
                remote.send(venv.step_wait())
            elif cmd == "reset":
                venv._seeds, venv._options = data  # this group's share of the next reset's
                obs = venv.reset()
                remote.send((obs, venv.reset_infos))
            elif cmd == "spaces":
                remote.send((venv.observation_space, venv.action_space))
            elif cmd == "get_attr":
                remote.send(venv.get_attr(*data))
            elif cmd == "set_attr":
                venv.set_attr(*data)
                remote.send([])
            elif cmd == "env_method":
                name, args, kwargs, idx = data
                remote.send(venv.env_method(name, *args, indices=idx, **kwargs))
            elif cmd == "is_wrapped":
                remote.send(venv.env_is_wrapped(*data))
            elif cmd == "images":
                remote.send(venv.get_images())
            elif cmd == "close":
                venv.close()
                remote.close()
                return
            else:
                raise NotImplementedError(f"{cmd!r} is not a GroupedSubprocVecEnv command")
    except (EOFError, KeyboardInterrupt):
        venv.close()


def _stack(parts: list):
    """Per-group observations stacked along the env axis (a dict's per key)."""
    if isinstance(parts[0], dict):
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return np.concatenate(parts)


class GroupedSubprocVecEnv(VecEnv):
    """``len(env_fns)`` envs in ``workers`` processes, as equal groups in order.

    Args:
        env_fns: One function per env that builds it (as for ``SubprocVecEnv``).
        workers: Processes (>= 1, at most the envs): env ``i`` runs in group
            ``i * workers // len(env_fns)``.
        start_method: ``multiprocessing``'s (default ``forkserver`` where there is one, else
            ``spawn``, as SB3's).
    """

    def __init__(
        self,
        env_fns: Sequence[Callable],
        workers: int,
        start_method: str | None = None,
    ) -> None:
        n = len(env_fns)
        if not 1 <= workers <= n:
            raise ValueError(f"workers must be in [1, {n}] for {n} envs, got {workers}")
        self.groups = [list(g) for g in np.array_split(np.arange(n), workers)]
        if start_method is None:
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        ctx = mp.get_context(start_method)
        self.remotes, work_remotes = zip(*[ctx.Pipe() for _ in self.groups], strict=True)
        self.processes = []
        for work, remote, group in zip(work_remotes, self.remotes, self.groups, strict=True):
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            proc = ctx.Process(target=_worker, args=(work, remote, fns), daemon=True)
            proc.start()
            self.processes.append(proc)
            work.close()
        self.closed = False
        self.waiting = False
        self.remotes[0].send(("spaces", None))
        obs_space, act_space = self.remotes[0].recv()
        super().__init__(n, obs_space, act_space)

    def _where(self, indices) -> list[tuple[int, list[int]]]:
        """(group, its local indices) for the envs ``indices`` names, in group order."""
        wanted = set(self._get_indices(indices))
        out = []
        for k, group in enumerate(self.groups):
            local = [j for j, i in enumerate(group) if i in wanted]
            if local:
                out.append((k, local))
        return out

    def step_async(self, actions: np.ndarray) -> None:
        for remote, group in zip(self.remotes, self.groups, strict=True):
            remote.send(("step", actions[group[0] : group[-1] + 1]))
        self.waiting = True

    def step_wait(self):
        results = [remote.recv() for remote in self.remotes]
        self.waiting = False
        obs, rews, dones, infos = zip(*results, strict=True)
        return (
            _stack(list(obs)),
            np.concatenate(rews),
            np.concatenate(dones),
            [info for part in infos for info in part],
        )

    def reset(self):
        for remote, group in zip(self.remotes, self.groups, strict=True):
            seeds = [self._seeds[i] for i in group]
            options = [self._options[i] for i in group]
            remote.send(("reset", (seeds, options)))
        results = [remote.recv() for remote in self.remotes]
        obs, infos = zip(*results, strict=True)
        self.reset_infos = [info for part in infos for info in part]
        self._reset_seeds()
        self._reset_options()
        return _stack(list(obs))

    def close(self) -> None:
        if self.closed:
            return
        if self.waiting:
            for remote in self.remotes:
                remote.recv()
        for remote in self.remotes:
            remote.send(("close", None))
        for proc in self.processes:
            proc.join()
        self.closed = True

    def get_images(self) -> Sequence[np.ndarray | None]:
        for remote in self.remotes:
            remote.send(("images", None))
        return [img for remote in self.remotes for img in remote.recv()]

    def _gather(self, cmd: str, indices, make) -> list:
        where = self._where(indices)
        for k, local in where:
            self.remotes[k].send((cmd, make(local)))
        return [x for k, _ in where for x in self.remotes[k].recv()]

    def get_attr(self, attr_name: str, indices=None) -> list:
        return self._gather("get_attr", indices, lambda local: (attr_name, local))

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        self._gather("set_attr", indices, lambda local: (attr_name, value, local))

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return self._gather(
            "env_method", indices, lambda local: (method_name, method_args, method_kwargs, local)
        )

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return self._gather("is_wrapped", indices, lambda local: (wrapper_class, local))
