"""The bounded cache behind every cache of the sensor and the particle liquid."""

import pytest

from pour_gym.cache import BoundedCache


def test_the_oldest_entry_goes_first():
    c = BoundedCache(2)
    c["a"], c["b"] = 1, 2
    assert c.get("a") == 1  # a hit does not refresh by default
    c["c"] = 3
    assert list(c) == ["b", "c"] and "a" not in c and c.get("a") is None and len(c) == 2


def test_a_refreshing_cache_evicts_the_least_recently_used():
    c = BoundedCache(2, refresh=True)
    c["a"], c["b"] = 1, 2
    assert c["a"] == 1
    c["c"] = 3
    assert list(c) == ["a", "c"]


def test_kept_keys_stay_and_count_towards_the_size():
    c = BoundedCache(3, keep=lambda k: k.startswith("crop"))
    c["crop"] = 0
    for k in "wxyz":
        c[k] = 1
    assert list(c) == ["crop", "y", "z"]
    only = BoundedCache(1, keep=lambda k: True)
    only["a"], only["b"] = 1, 2
    assert list(only) == ["a", "b"]  # nothing it may evict


def test_setting_a_key_again_makes_it_the_newest_and_clear_empties():
    c = BoundedCache(2)
    c["a"], c["b"] = 1, 2
    c["a"] = 10
    c["c"] = 3
    assert list(c) == ["a", "c"] and c["a"] == 10
    with pytest.raises(KeyError):
        c["b"]
    c.clear()
    assert len(c) == 0


def test_a_cache_of_no_entries_is_refused():
    with pytest.raises(ValueError, match="at least 1"):
        BoundedCache(0)
