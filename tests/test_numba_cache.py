"""numba's on-disk cache under processes that save at once (:mod:`pour_gym.numba_cache`)."""

import multiprocessing as mp
import time

import pytest

from pour_gym import numba_cache

pytestmark = pytest.mark.skipif(numba_cache.fcntl is None, reason="no fcntl (Windows)")

ROUNDS = 6
WORKERS = 3


def _save_at_once(cache_dir: str, worker: int, barrier, locked: bool) -> None:
    """Each round, save this worker's signature of one function the moment the others do."""
    from numba.core import caching

    cls = caching.IndexDataCacheFile
    if not locked:  # numba's own methods, as before pour_gym installs its lock
        cls.save = cls.save.__wrapped__
        cls.load = cls.load.__wrapped__
    load_index, save_data = cls._load_index, cls._save_data

    def slow_load_index(self):
        overloads = load_index(self)
        time.sleep(0.02)  # descheduled between reading the index and writing it back
        return overloads

    def slow_save_data(self, name, data):
        # Signatures' code takes different times to serialise and write (the particle kernels'
        # two variants are 114 and 201 kB), so index and data need not end with one writer.
        time.sleep(0.01 * (WORKERS - worker))
        save_data(self, name, data)

    cls._load_index, cls._save_data = slow_load_index, slow_save_data
    for r in range(ROUNDS):
        cache = cls(cache_dir, f"kernel_{r}", source_stamp=("stamp", r))
        barrier.wait()
        cache.save(("signature", worker), ("machine code of signature", worker))


def _run(tmp_path, locked: bool) -> dict:
    """What each (round, signature)'s cache entry loads after the processes saved at once."""
    from numba.core.caching import IndexDataCacheFile

    tmp_path.mkdir()
    ctx = mp.get_context("fork")
    barrier = ctx.Barrier(WORKERS)
    procs = [
        ctx.Process(target=_save_at_once, args=(str(tmp_path), w, barrier, locked))
        for w in range(WORKERS)
    ]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    loaded = {}
    for r in range(ROUNDS):
        cache = IndexDataCacheFile(str(tmp_path), f"kernel_{r}", source_stamp=("stamp", r))
        for w in range(WORKERS):
            loaded[r, w] = cache.load(("signature", w))
    return loaded


def test_every_entry_loads_its_own_code_and_numbas_alone_do_not(tmp_path):
    """Three processes saving three signatures of one function at once: with the lock every
    signature's entry is kept and loads its own code; numba's methods alone leave entries that
    load another signature's code, which segfaults when called."""
    assert numba_cache.install()  # idempotent: pour_gym's import installed it
    locked = _run(tmp_path / "locked", locked=True)
    own = {(r, w): ("machine code of signature", w) for r in range(ROUNDS) for w in range(WORKERS)}
    assert locked == own
    plain = _run(tmp_path / "numba", locked=False)
    assert any(got not in (None, own[k]) for k, got in plain.items()), plain
