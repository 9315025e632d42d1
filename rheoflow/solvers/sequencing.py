"""Grid sequencing (nested iteration): the continuation on coarse grids, a few Newton steps on the finest.

Every level of the continuation in the regularisation scale (:mod:`rheoflow.solvers.continuation`)
costs several Newton steps, and on the finest grid each step is a large linear solve. Nested iteration
(Kelley, Solving Nonlinear Equations with Newton's Method, SIAM 2003, sect. 1.9; the "full multigrid"
start of Brandt 1977) solves the whole continuation on the coarsest grid of a hierarchy, where it is
cheap, then interpolates the answer to the next finer grid and solves there at the target scale only,
from that start, and so on up to the finest grid. The interpolated solution of a grid ``h`` differs
from the discrete solution on ``h/2`` by the discretisation error, so the Newton steps per grid stay
few and the cost is dominated by the last grid's handful of solves (docs/numerics.md, "Grid
sequencing"; measured in docs/performance.md).

The answer is the discrete solution on the finest grid to the same relative residual ``rtol`` as a
direct continuation there: only the starting point of its Newton iteration differs.

Grids: each coarser grid keeps every other face of the finer one along every axis with more than
``coarsest`` cells (graded spacings stay graded, a domain's extent is kept exactly), down to
``coarsest`` cells per axis. Interpolation between grids is separable piecewise-linear in the cell
centres (constant beyond the outer centres), field by field; an iteration with a state of its own
(the primal-dual Newton's dual variable on the faces) takes it from the coarser grid's iteration
(``carry``; faces by :func:`interpolate_faces`). A grid whose solve fails ends the sequence: its answer is interpolated to the finest
grid and returned unconverged, with the failing grid named in the message.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..problem import Axis, Problem
from .continuation import Record, continuation


def coarsen(axis: Axis) -> Axis:
    """Every other face; an odd number of cells keeps the last face (its last cell is wider)."""
    faces = axis.faces[::2]
    if faces[-1] != axis.faces[-1]:
        faces = np.append(faces, axis.faces[-1])
    return Axis(axis.name, faces)


def hierarchy(problem: Problem, coarsest: int, max_grids: int) -> list[Problem]:
    """The problem on successively coarser grids, finest first (only the problem itself if no axis
    has more than ``2 coarsest`` cells)."""
    grids = [problem]
    while len(grids) < max_grids:
        axes = grids[-1].axes
        if not any(a.cells >= 2 * coarsest for a in axes):
            break
        coarse = tuple(coarsen(a) if a.cells >= 2 * coarsest else a for a in axes)
        grids.append(dataclasses.replace(grids[-1], axes=coarse))
    return grids


def _interpolation(source: np.ndarray, target: np.ndarray):
    """Indices and weights of piecewise-linear interpolation from ``source`` to ``target`` points."""
    if len(source) == 1:
        zeros = np.zeros(len(target), int)
        return zeros, zeros, np.zeros(len(target))
    hi = np.clip(np.searchsorted(source, target), 1, len(source) - 1)
    lo = hi - 1
    # constant beyond the outer centres: measured on the heap 144 x 160, linear extrapolation there
    # costs more Newton steps on the finer grids (14 against 10 on the finest)
    w = np.clip((target - source[lo]) / (source[hi] - source[lo]), 0.0, 1.0)
    return lo, hi, w


def _resample(values: np.ndarray, sources, targets) -> np.ndarray:
    """``values`` on the tensor grid of the points ``sources`` (one array per axis, the first axis
    fastest, i.e. the last array index) resampled onto the points ``targets``, axis by axis."""
    for k, (a, b) in enumerate(zip(sources, targets)):
        axis = values.ndim - 1 - k
        lo, hi, w = _interpolation(a, b)
        shape_w = [1] * values.ndim
        shape_w[axis] = len(w)
        w = w.reshape(shape_w)
        values = np.take(values, lo, axis=axis) * (1 - w) + np.take(values, hi, axis=axis) * w
    return values


def interpolate(x: np.ndarray, source: Problem, target: Problem, n_fields: int) -> np.ndarray:
    """The stacked unknowns ``x`` (FiPy cell order, ``n_fields`` fields) of ``source``'s grid on
    ``target``'s grid."""
    centres = lambda p: [a.centres for a in p.axes]  # noqa: E731
    return np.concatenate([_resample(q.reshape(source.shape[::-1]), centres(source), centres(target)).reshape(-1)
                           for q in np.split(np.asarray(x, float), n_fields)])


def face_families(problem: Problem) -> list[list[np.ndarray]]:
    """The faces of ``problem``'s grid in FiPy's order, as tensor grids of points: in 1-D the faces; in
    2-D first the faces normal to the second axis (at the first axis's centres and the second's faces),
    then those normal to the first (at its faces and the second's centres)."""
    axes = problem.axes
    if len(axes) == 1:
        return [[axes[0].faces]]
    x, y = axes
    return [[x.centres, y.faces], [x.faces, y.centres]]


def interpolate_faces(w: np.ndarray, source: Problem, target: Problem) -> np.ndarray:
    """A vector field on the faces (``(dim, n_faces)``, FiPy face order) of ``source``'s grid on
    ``target``'s: piecewise-linear within each family of faces (:func:`face_families`)."""
    return resample_families(w, face_families(source), face_families(target))


def resample_families(values: np.ndarray, sources, targets) -> np.ndarray:
    """A field ``values`` (``(k, n)``) stored family after family, each family on a tensor grid of points
    (``sources``: per family one array per axis, the first axis fastest), resampled family by family
    onto the grids ``targets``: piecewise-linear, constant beyond the outer points."""
    parts, start = [], 0
    for points, new in zip(sources, targets):
        shape = [len(p) for p in points][::-1]
        block = values[:, start:start + int(np.prod(shape))].reshape(len(values), *shape)
        start += int(np.prod(shape))
        parts.append(_resample(block, points, new).reshape(len(values), -1))
    return np.concatenate(parts, axis=1)


def sequenced(problem: Problem, levels, x0, make, rtol, max_iterations, coarsest, max_grids,
              level_rtol, progress=None, between=None):
    """Solve ``problem`` by nested iteration; returns ``(system, x, record, grids)``.

    ``make(problem) -> (system, iteration)`` builds the discrete system and its nonlinear iteration on
    one grid. ``x0`` (unknowns on the finest grid, or None) is carried down to the coarsest grid,
    where the whole continuation ``levels`` runs; every finer grid then solves at ``levels[-1]`` from
    the interpolated answer (with ``between``, its step controlled: :func:`continuation`). ``grids`` lists, finest last, each grid's shape, Newton iterations,
    linear solves and local Newton steps (``local``: :mod:`rheoflow.solvers.elimination`)."""
    problems = hierarchy(problem, coarsest, max_grids)[::-1]  # coarsest first
    system, iteration = make(problems[0])
    x = system.initial(None, levels[-1]) if x0 is None else \
        interpolate(x0, problem, problems[0], len(system.names))
    total, grids = Record(), []
    for k, p in enumerate(problems):
        if k:
            coarse = iteration
            system, iteration = make(p)
            x = interpolate(x, problems[k - 1], p, len(system.names))
            iteration.carry(coarse, problems[k - 1], p, levels[-1])
        run = levels if k == 0 else levels[-1:]  # measured: redoing the last two levels costs more
        report = progress if k == 0 or progress is None else \
            (lambda _k, _n, r, tol, rec, law: progress(len(levels) - 1, len(levels), r, tol, rec, law))
        x, rec = continuation(system, run, x, iteration, rtol, level_rtol,
                              max_iterations - total.iterations, report, between if k == 0 else None)
        total.iterations += rec.iterations
        total.linear_solves += rec.linear_solves
        total.history += rec.history
        elimination = iteration.elimination
        grids.append({"shape": p.shape, "iterations": rec.iterations, "linear_solves": rec.linear_solves,
                      "local": elimination.iterations if elimination else 0})
        total.message, total.floor, total.floor_limited = rec.message, rec.floor, rec.floor_limited
        total.inserted += rec.inserted
        if not rec.converged:
            total.message = f"grid {'x'.join(map(str, p.shape))}: {rec.message}"
            if k < len(problems) - 1:
                system = make(problems[-1])[0]
                x = interpolate(x, p, problems[-1], len(system.names))
            return system, x, total, grids
    total.converged = True
    return system, x, total, grids
