"""Timing helpers for the benchmark: batches of calls, warm-up, median with min and max.

Each repeat times a batch of calls with ``time.perf_counter_ns`` (the garbage
collector off, as ``timeit`` does) and divides by the batch size. Candidates
that are compared with each other are timed interleaved, repeat by repeat,
so a slow spell of a noisy machine falls on all of them alike.
"""

from __future__ import annotations

import gc
import math
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

#: Nanoseconds per unit of the figures this module makes.
UNITS = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}


@dataclass(frozen=True)
class Figure:
    """One measured figure: median, min and max over repeats.

    Attributes:
        median: median over the repeats.
        min: smallest repeat.
        max: largest repeat.
        unit: unit of the three values (``us``, ``s``, ``1/s``, ``x`` ...).
        repeats: number of repeats.
        batch: calls timed together in each repeat (1 for whole runs).
    """

    median: float
    min: float
    max: float
    unit: str
    repeats: int
    batch: int = 1

    @classmethod
    def from_samples(cls, samples: Sequence[float], unit: str, batch: int = 1) -> Figure:
        """The figure of ``samples`` (one value per repeat)."""
        if not samples:
            raise ValueError("a figure needs at least one sample")
        return cls(statistics.median(samples), min(samples), max(samples), unit, len(samples), batch)

    def as_dict(self) -> dict[str, float | int | str]:
        """The figure for ``bench.json``."""
        return {
            "median": self.median,
            "min": self.min,
            "max": self.max,
            "unit": self.unit,
            "repeats": self.repeats,
            "batch": self.batch,
        }


@dataclass(frozen=True)
class Candidate:
    """A function to time, called on its arguments in turn (``arguments[k % len]`` on call k).

    Cycling through two or more arguments makes every call see a change of
    its input, so a cached result cannot be what is timed.
    """

    function: Callable[[Any], object]
    arguments: Sequence[Any]


def _run_batch(function: Callable[[Any], object], calls: Sequence[Any]) -> int:
    """Nanoseconds for ``function(a)`` over ``calls``, garbage collector off."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        start = time.perf_counter_ns()
        for argument in calls:
            function(argument)
        return time.perf_counter_ns() - start
    finally:
        if enabled:
            gc.enable()


def _batch_calls(candidate: Candidate, batch_seconds: float, warmup_calls: int) -> list[Any]:
    """Warm ``candidate`` up, then the argument list of one batch lasting about ``batch_seconds``."""
    arguments = list(candidate.arguments)
    if not arguments:
        raise ValueError("a candidate needs at least one argument")
    warmup = [arguments[k % len(arguments)] for k in range(max(warmup_calls, len(arguments)))]
    _run_batch(candidate.function, warmup)
    probe = arguments * max(1, 8 // len(arguments))
    per_call_ns = max(_run_batch(candidate.function, probe) / len(probe), 1.0)
    size = max(len(arguments), math.ceil(batch_seconds * 1e9 / per_call_ns))
    size = math.ceil(size / len(arguments)) * len(arguments)
    return [arguments[k % len(arguments)] for k in range(size)]


def time_candidates(
    candidates: Mapping[str, Candidate],
    *,
    repeats: int,
    batch_seconds: float,
    warmup_calls: int = 20,
    unit: str = "us",
) -> dict[str, Figure]:
    """Time per call of each candidate, interleaved over ``repeats``.

    Args:
        candidates: name -> what to call.
        repeats: repeats per candidate; the figure is their median, min and max.
        batch_seconds: each repeat of a candidate lasts about this long (at least one call per argument).
        warmup_calls: calls before timing starts.
        unit: one of :data:`UNITS`.
    """
    scale = UNITS[unit]
    batches = {name: _batch_calls(candidate, batch_seconds, warmup_calls) for name, candidate in candidates.items()}
    samples: dict[str, list[float]] = {name: [] for name in candidates}
    for _ in range(repeats):
        for name, candidate in candidates.items():
            calls = batches[name]
            samples[name].append(_run_batch(candidate.function, calls) / len(calls) / scale)
    return {name: Figure.from_samples(values, unit, len(batches[name])) for name, values in samples.items()}


def time_call(function: Callable[[], object]) -> tuple[float, object]:
    """Seconds for one call of ``function`` (garbage collector on: whole runs allocate), and its result."""
    start = time.perf_counter_ns()
    result = function()
    return (time.perf_counter_ns() - start) / UNITS["s"], result
