"""What must happen once per process even when threads ask for it at the same moment (a sweep
runs its chunks on threads): loading a compiled library.

``functools.lru_cache`` alone is thread-safe for its table but not for the first call: two
threads that miss at once both run the function, which here means two compilers building the
same library and two ctypes handles, each given its function signatures separately.
"""
from __future__ import annotations

import functools
import threading
from typing import Callable, TypeVar

__all__ = ["cached_once"]

F = TypeVar("F", bound=Callable)


def cached_once(fn: F) -> F:
    """``functools.lru_cache(maxsize=None)(fn)`` whose calls are serialised: a value is
    computed once per key, and a thread that asks while another computes it waits for that
    value. ``cache_clear`` is kept (tests use it). Holding the lock costs ~0.1 µs per call;
    the loaders are called a few times per Simulator."""
    cached = functools.lru_cache(maxsize=None)(fn)
    lock = threading.Lock()

    @functools.wraps(fn)
    def call(*args):
        with lock:
            return cached(*args)

    call.cache_clear = cached.cache_clear
    call.cache_info = cached.cache_info
    return call  # type: ignore[return-value]
