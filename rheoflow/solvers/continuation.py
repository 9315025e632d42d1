"""The steady core's outer loop: continuation in the regularisation scale, for any nonlinear iteration.

For each scale ``eps_k`` of a decreasing schedule (a few large steps, e.g. 1e-1, 1e-3, 1e-5, target,
in units of sqrt(g/d)), the iteration solves ``R(x; eps_k) = 0`` from the previous level's answer.
Intermediate levels stop at a loose tolerance (``level_rtol``), the last at ``rtol``. Convergence is
measured by the relative residual ``|R|_2 / |R_ref|_2``, ``R_ref`` the residual of the zero velocity
(the driving forces). Where ``rtol`` lies below the round-off floor of the residual (a moving rigid
plug), an iteration that stalls beneath that floor ends the level as converged, and the record says so
(:func:`stalled_at_floor`). A residual that is not finite ends the loop unconverged: no answer built
on NaN or infinity is reported as a solution.

An iteration (Newton, Picard) is an object with ``start(x, law) -> |R|`` (prepare a level),
``step(x, law) -> (x, |R|, linear solves)`` (one iteration), a ``unit`` ("Newton iterations") and
``stall_reduction`` (the decrease below which an iteration at the floor counts as stalled). On a coupled
system (a law with an extra field, ``system.coupled``) an iteration with ``predict(x, law, next_law) ->
(x, linear solves)`` (Newton's tangent predictor) moves the answer of each level towards the next before
it starts: there the drops of ``eps`` otherwise cost about seven damped Newton steps each (nonlocal
fluidity on the heap 36 x 80: 34 iterations without, 16 and 2 predictor solves with, the predictor's with
the factors of the level's last step). Single-field
systems start each level from the last answer, as measured fastest for them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import NotConvergedError


@dataclass
class Record:
    """What an iteration cost: nonlinear iterations, linear solves, residual after each iteration."""

    iterations: int = 0
    linear_solves: int = 0
    history: list = field(default_factory=list)
    converged: bool = False
    message: str = ""
    floor: float = 0.0  # relative residual round-off can produce, at the end
    floor_limited: bool = False


def stalled_at_floor(rec, system, x, law, ref, r, r_before, reduction=0.5) -> bool:
    """True when the residual ``r`` no longer falls (above ``reduction`` times ``r_before``: half for
    Newton, whose steps square the residual; no decrease at all for a linearly converging Picard)
    and lies beneath the round-off floor of the residual: the solution is as exact as the
    arithmetic allows."""
    rec.floor = system.residual_floor(x, law) / ref
    if r <= rec.floor and r > reduction * r_before:
        rec.floor_limited = True
        return True
    return False


def continuation(system, levels, x, iteration, rtol, level_rtol, max_iterations,
                 progress=None) -> tuple[np.ndarray, Record]:
    """Solve on each rheology of ``levels`` in turn (the last is the target) with ``iteration``.
    ``progress(level, levels, residual, tolerance, record)`` is called after every iteration."""
    rec = Record()
    ref = system.reference_norm(levels[0])
    predict = getattr(iteration, "predict", None) if getattr(system, "coupled", False) else None
    for k, law in enumerate(levels):
        tol = rtol if k == len(levels) - 1 else max(rtol, level_rtol)
        try:
            if k > 0 and predict is not None:
                x, solves = predict(x, levels[k - 1], law)
                rec.linear_solves += solves
            if hasattr(iteration, "goal"):
                iteration.goal = tol * ref
            r = iteration.start(x, law) / ref
            while r > tol or not math.isfinite(r):
                if not math.isfinite(r):
                    rec.message = f"non-finite residual ({r}) after {rec.iterations} {iteration.unit}"
                    return x, rec
                if rec.iterations >= max_iterations:
                    rec.message = f"no convergence in {max_iterations} {iteration.unit} (residual {r:.2e})"
                    return x, rec
                x, r_abs, solves = iteration.step(x, law)
                r, r_before = r_abs / ref, r
                rec.iterations += 1
                rec.linear_solves += solves
                rec.history.append(r)
                if progress:
                    progress(k, len(levels), r, tol, rec)
                if r > tol and stalled_at_floor(rec, system, x, law, ref, r, r_before, iteration.stall_reduction):
                    break
        except NotConvergedError as exc:  # a linear solver that gave up
            rec.message = str(exc)
            return x, rec
    if not np.all(np.isfinite(x)):
        rec.message = "the iteration produced non-finite values"
        return x, rec
    rec.converged = True
    rec.floor = system.residual_floor(x, levels[-1]) / ref
    return x, rec
