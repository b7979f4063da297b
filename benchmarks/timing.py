"""Timers for the benchmarks: wall and CPU time, best of repeats, interleaved comparisons.

Every measurement records both the wall-clock time and the CPU time of this
process (:func:`time.process_time`). The simulator, numba's kernels and PPO
with one torch thread are single-threaded, so on an idle machine the two
agree; on a shared machine the wall time also counts the time spent waiting
for a core, and the CPU time is the cost of the work on one core.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable, Hashable, Mapping
from typing import Any, TypeVar

K = TypeVar("K", bound=Hashable)

__all__ = ["Progress", "Stopwatch", "interleaved", "summary"]


class Stopwatch:
    """Accumulates wall and CPU seconds over the ``with`` blocks it times."""

    def __init__(self) -> None:
        self.wall = 0.0
        self.cpu = 0.0
        self._wall0 = self._cpu0 = 0.0

    def start(self) -> Stopwatch:
        """Start timing (again)."""
        self._wall0, self._cpu0 = time.perf_counter(), time.process_time()
        return self

    def stop(self) -> None:
        """Add the time since :meth:`start`."""
        self.cpu += time.process_time() - self._cpu0
        self.wall += time.perf_counter() - self._wall0

    def __enter__(self) -> Stopwatch:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def seconds(self) -> tuple[float, float]:
        """(wall, CPU) seconds so far."""
        return self.wall, self.cpu


def _rates(seconds: list[float], count: int) -> tuple[float | None, float | None]:
    rates = [count / s for s in seconds if s > 0.0]
    return (max(rates), statistics.median(rates)) if rates else (None, None)


def summary(seconds: list[tuple[float, float]], count: int) -> dict[str, Any]:
    """Rates (operations/s) from repeated ``(wall s, CPU s)`` timings of ``count`` operations.

    Returns ``per_s`` and ``median_per_s`` (wall clock, best and median of the
    repeats), ``cpu_per_s`` and ``median_cpu_per_s`` (CPU time), ``repeats``.
    """
    best, median = _rates([w for w, _ in seconds], count)
    cpu_best, cpu_median = _rates([c for _, c in seconds], count)
    return {
        "per_s": best,
        "median_per_s": median,
        "cpu_per_s": cpu_best,
        "median_cpu_per_s": cpu_median,
        "repeats": len(seconds),
    }


def interleaved(
    runs: Mapping[K, Callable[[], tuple[float, float]]], repeat: int, count: Mapping[K, int]
) -> dict[K, dict[str, Any]]:
    """Run each timed callable ``repeat`` times, alternating between them.

    Each callable performs ``count[name]`` operations and returns the
    ``(wall, CPU)`` seconds they took (so it can leave its set-up out).
    Alternating spreads a change of load on a shared machine over all the
    candidates. Returns :func:`summary` per name.
    """
    seconds: dict[K, list[tuple[float, float]]] = {name: [] for name in runs}
    for _ in range(repeat):
        for name, run in runs.items():
            seconds[name].append(run())
    return {name: summary(seconds[name], count[name]) for name in runs}


class Progress:
    """Progress lines on stderr (``enabled=False``: silent)."""

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self._start = time.perf_counter()

    def __call__(self, message: str) -> None:
        if self.enabled:
            elapsed = time.perf_counter() - self._start
            print(f"[bench {elapsed:6.1f} s] {message}", file=sys.stderr, flush=True)
