"""A bounded cache: the one helper behind every cache of pour_gym that keeps a few recent
results (renders, rays, the device model's noise-free part, settled liquids)."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class KeepEqual:
    """A :class:`BoundedCache` keep rule: the keys equal to ``value`` (with ``first``: the keys
    whose first item is). A class, not a closure, so that a cache holding it pickles."""

    value: Hashable
    first: bool = False

    def __call__(self, key: Hashable) -> bool:
        return (key[0] if self.first else key) == self.value


class BoundedCache:
    """A dict of at most ``size`` entries, the oldest evicted first.

    Args:
        size: The most entries kept (>= 1).
        keep: Keys never evicted (e.g. the crop's, reused by every window inside it); they
            count towards ``size``.
        refresh: A hit makes its entry the newest (least recently used evicted first) instead
            of keeping the order of insertion.
    """

    def __init__(
        self, size: int, keep: Callable[[Hashable], bool] | None = None, refresh: bool = False
    ) -> None:
        if size < 1:
            raise ValueError(f"a cache holds at least 1 entry, got size {size}")
        self.size = size
        self._keep = keep
        self._refresh = refresh
        self._items: OrderedDict = OrderedDict()

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items

    def __iter__(self):
        return iter(self._items)

    def get(self, key: Hashable, default: Any = None) -> Any:
        """The value kept under ``key`` (a hit refreshes it when the cache refreshes)."""
        if key not in self._items:
            return default
        if self._refresh:
            self._items.move_to_end(key)
        return self._items[key]

    def __getitem__(self, key: Hashable) -> Any:
        if key not in self._items:
            raise KeyError(key)
        return self.get(key)

    def __setitem__(self, key: Hashable, value: Any) -> None:
        """Keep ``value`` as the newest entry, evicting the oldest evictable ones beyond
        ``size``."""
        self._items.pop(key, None)
        self._items[key] = value
        while len(self._items) > self.size:
            old = next((k for k in self._items if self._keep is None or not self._keep(k)), None)
            if old is None:  # every entry is one to keep
                break
            del self._items[old]

    def clear(self) -> None:
        self._items.clear()
