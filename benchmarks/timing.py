"""Timing helper shared by the benchmark scripts (run them as ``python benchmarks/NAME.py``)."""
from __future__ import annotations

import time

import rheoflow


def best_run(config, repeat: int):
    """(best wall time [s], its Result) of ``repeat`` runs of ``config``: the minimum is the least
    disturbed by other load on a shared machine."""
    best = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = rheoflow.run(config)
        elapsed = time.perf_counter() - start
        if best is None or elapsed < best[0]:
            best = (elapsed, result)
    return best
