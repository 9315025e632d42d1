"""A grid's discrete system (:class:`~rheoflow.solvers.system.System`), built with the memory
hygiene large grids need (docs/numerics.md, "Grid sequencing"; docs/performance.md)."""
from __future__ import annotations

import math

from .dual_system import DualSystem

COLLECT_FROM = 10000  # cells from which the system's build ends with a garbage collection (build_system)
MMAP_FROM = 100000  # cells from which large blocks are mapped and unmapped, not kept by malloc (build_system)
MMAP_THRESHOLD = 16 << 20  # bytes; heap 1000 x 1000 (with cvxopt / without): 24.0 s, 1704 MiB / 36.9 s, 1750 MiB
# (4 MiB: 25.5 s, 1593 / 38.1 s, 1695, large arrays faulted in again each Newton step; 32 MiB: 24.5 s,
# 1728 / 36.0 s, 1834, near the 2 GB goal); 576 x 640: 4 MiB 7.9 s, 32 MiB 7.3 s


def build_system(problem):
    """The discrete system of ``problem`` (:class:`rheoflow.solvers.system.System`).

    On large grids a garbage collection follows: FiPy's mesh, which the operators are built from and
    do not keep, lies in reference cycles that only the cycle collector frees, and the solve itself
    allocates too few Python objects to trigger it (heap 576 x 640, 184,320 cells: 160 of the build's
    290 MiB were such garbage; 1000 x 1000: ~430 MiB, alive through the whole solve). From
    ``MMAP_FROM`` cells, glibc's malloc is told to map every block of at least ``MMAP_THRESHOLD``
    bytes on its own (``mallopt(M_MMAP_THRESHOLD)``, for the rest of the process), so that a freed
    array or factor goes back to the system instead of staying in the heap, where the next, differently
    sized ones did not fit into it (its default threshold rises to 32 MiB after the first large free)."""
    import gc

    from .system import System

    if problem_cells(problem) >= MMAP_FROM:
        _map_large_blocks()
    system = System(problem)
    if system.n_cells >= COLLECT_FROM:
        gc.collect()
    return system


def problem_cells(problem) -> int:
    return math.prod(problem.shape)


_MAPPED = False


def _map_large_blocks() -> None:
    global _MAPPED
    if _MAPPED:
        return
    _MAPPED = True
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").mallopt(-3, MMAP_THRESHOLD)  # M_MMAP_THRESHOLD (glibc's malloc.h)
    except (OSError, AttributeError):  # not glibc: its own allocator stands
        pass


def discrete_system(problem, discretization):
    """The discrete system of ``problem`` on ``discretization`` (``solver.discretization``): the FV
    :class:`~rheoflow.solvers.system.System`, or the P1 :class:`~rheoflow.solvers.dual_system.DualSystem`
    beside it (whose result fields use the FV grid's cell geometry)."""
    system = build_system(problem)
    return DualSystem(system) if discretization == "p1_dual" else system
