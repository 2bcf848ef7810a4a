"""Replay of particle-liquid steps already computed: an exact memo of a deterministic solver.

The particle liquid's state after a control step is a function of its state before and of the
bottle's poses through the step (the kernels draw no random numbers). Pours of a grid that
start from the same fill and are commanded alike for a while (the paper's controller tilts
every pour of a condition at the same search speed until it sees liquid, ~60 % of a pour)
therefore pass through the same states, bit for bit. :class:`ReplayCache` keeps the states
reached, keyed by a digest of the start and of every pose since, so that a step seen before is
copied instead of solved; a pour whose commands part from the stored ones is solved from there.

Nothing approximate happens: a key names a state's whole history, and a stored state is the
solver's own output for it. The cache is per process (a grid's pours of the same fill are run
in one worker, see ``pour_gym.commands.evaluate.runner``) and bounded in bytes, least recently
used first out. ``POUR_GYM_REPLAY_MB`` sets the bound (0 turns the replay off).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections import OrderedDict

import numpy as np

DEFAULT_MB = 256.0


def digest(*parts) -> bytes:
    """A 20-byte digest of arrays (their bytes, shape and dtype) and plain values (their repr)."""
    h = hashlib.blake2b(digest_size=20)
    for p in parts:
        if isinstance(p, np.ndarray):
            a = np.ascontiguousarray(p)
            h.update(repr((a.shape, a.dtype.str)).encode())
            h.update(a.tobytes())
        elif isinstance(p, bytes):
            h.update(p)
        else:
            h.update(repr(p).encode())
        h.update(b"|")
    return h.digest()


class ReplayCache:
    """States by the digest of their history, least recently used evicted beyond ``max_mb``.

    Args:
        max_mb: Bound on the stored arrays, MiB (0: store nothing).
    """

    def __init__(self, max_mb: float = DEFAULT_MB) -> None:
        self.max_bytes = int(max(0.0, float(max_mb)) * 2**20)
        self._states: OrderedDict[bytes, tuple[np.ndarray, ...]] = OrderedDict()
        self._bytes = 0
        self.hits = 0
        self.misses = 0

    @property
    def enabled(self) -> bool:
        return self.max_bytes > 0

    def get(self, key: bytes) -> tuple[np.ndarray, ...] | None:
        """The stored state for ``key`` (arrays the caller must copy from), or None."""
        return self.find(key)[1]

    def find(self, *keys: bytes | None) -> tuple[bytes | None, tuple[np.ndarray, ...] | None]:
        """The first of ``keys`` stored (None entries skipped) and its state, or (None, None);
        counted as one hit or one miss."""
        for key in keys:
            state = self._states.get(key) if key is not None else None
            if state is not None:
                self._states.move_to_end(key)
                self.hits += 1
                return key, state
        self.misses += 1
        return None, None

    def put(self, key: bytes, arrays: tuple[np.ndarray, ...]) -> None:
        """Store copies of ``arrays`` as the state for ``key``."""
        if not self.enabled or key in self._states:
            return
        state = tuple(np.array(a, copy=True) for a in arrays)
        size = sum(a.nbytes for a in state)
        if size > self.max_bytes:
            return
        self._states[key] = state
        self._bytes += size
        while self._bytes > self.max_bytes:
            _, old = self._states.popitem(last=False)
            self._bytes -= sum(a.nbytes for a in old)

    @contextlib.contextmanager
    def off(self):
        """Within the block nothing is replayed or stored (every step is solved)."""
        bound = self.max_bytes
        self.max_bytes = 0
        try:
            yield self
        finally:
            self.max_bytes = bound

    def clear(self) -> None:
        """Forget every state and the hit counts."""
        self._states.clear()
        self._bytes = 0
        self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._states)

    @property
    def nbytes(self) -> int:
        """Bytes of the stored arrays."""
        return self._bytes


def _bound_from_env() -> float:
    text = os.environ.get("POUR_GYM_REPLAY_MB", "")
    if not text:
        return DEFAULT_MB
    try:
        value = float(text)
    except ValueError:
        raise ValueError(
            f"POUR_GYM_REPLAY_MB must be a number of MiB (0 turns the replay off), got {text!r}"
        ) from None
    if value < 0:
        raise ValueError(f"POUR_GYM_REPLAY_MB must be >= 0 MiB, got {text!r}")
    return value


CACHE = ReplayCache(_bound_from_env())
"""The process's replay cache of the particle liquid."""
