"""Timers of the benchmark scripts: the accumulated time of a wrapped method, and the time per
call of a function."""

from __future__ import annotations

import time
from collections.abc import Callable


class CallTimer:
    """Accumulated seconds of a wrapped bound method, counted only once ``armed``."""

    def __init__(self, armed: bool = False) -> None:
        self.seconds = 0.0
        self.calls = 0
        self.armed = armed

    def wrap(self, fn):
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                if self.armed:
                    self.seconds += time.perf_counter() - start
                    self.calls += 1

        return timed


def seconds_per_call(fn: Callable[[], object], repeats: int, warmup: int = 5) -> float:
    """Mean wall seconds of ``fn()`` over ``repeats`` calls, after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats
