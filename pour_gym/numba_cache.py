"""A file lock around numba's on-disk cache, so that processes compiling at once cannot corrupt it.

numba's cache of a function is an index (``NAME.nbi``: each compiled signature -> a data file)
and numbered data files (``NAME.N.nbc``). Saving an entry reads the index, takes the first free
number, writes the index, then the data, with no lock between processes (numba issue #4807).
Two processes that compile two signatures of one function at the same moment (the
``Literal[int](0)`` and ``int64`` variants of a particle kernel, in ``pour-gym evaluate
--workers 2`` or ``pytest -n auto`` on a fresh checkout) both take number 1: the index of one
is left pointing at the other's machine code, and every later process that loads that
signature segfaults. :func:`install` makes each save (index and data together) and each load
(index, then data) hold an exclusive ``fcntl`` lock on ``NAME.nbi.lock`` beside the index, so
an index never names data written for another signature. Where ``fcntl`` is missing (Windows)
the cache is left as numba has it.
"""

from __future__ import annotations

import contextlib
import functools

try:
    import fcntl
except ImportError:  # Windows: no advisory locks here
    fcntl = None


@contextlib.contextmanager
def _locked(index_path: str):
    """Hold an exclusive lock on ``index_path + ".lock"`` (created if missing)."""
    try:
        fh = open(index_path + ".lock", "a")
    except OSError:  # a read-only cache folder: numba only loads from it
        yield
        return
    with fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _with_lock(method):
    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        with _locked(self._index_path):
            return method(self, *args, **kwargs)

    locked._pour_gym_locked = True
    return locked


def install() -> bool:
    """Lock numba's cache saves and loads in this process; True when installed (idempotent)."""
    if fcntl is None:
        return False
    from numba.core.caching import IndexDataCacheFile

    for name in ("save", "load"):
        method = getattr(IndexDataCacheFile, name)
        if not getattr(method, "_pour_gym_locked", False):
            setattr(IndexDataCacheFile, name, _with_lock(method))
    return True
