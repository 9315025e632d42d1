"""The steady core's outer loop: continuation in the regularisation scale, for any nonlinear iteration.

For each scale ``eps_k`` of a decreasing schedule (a few large steps, e.g. 1e-1, 1e-3, 1e-5, target,
in units of sqrt(g/d)), the iteration solves ``R(x; eps_k) = 0`` from the previous level's answer.
Intermediate levels stop at a loose tolerance (``level_rtol``), the last at ``rtol``.

When a level has converged is decided in one place, :class:`Verdict` (docs/numerics.md, "When a level
has converged"): by the relative residual ``|R|_2 / |R_ref|_2``, ``R_ref`` the residual of the zero
velocity (the driving forces), a scale no iterate can inflate. Where ``rtol`` lies below the
round-off floor of the residual (a moving rigid plug), a stall beneath that floor ends the level as
converged only if the answer is settled (:meth:`Verdict.at_floor`), and the record says so. A residual
that is not finite, an iterate that grows without bound (:meth:`Verdict.diverging`) and successive
steps whose line search could not reduce the residual end the level unconverged, with a message saying
which: no answer built on them is reported as a solution.
Grid sequencing (:mod:`rheoflow.solvers.sequencing`) and the exact solve
(:mod:`rheoflow.solvers.exact`) run their levels through :func:`continuation`, so they inherit it.

An iteration (Newton, Picard) is an object with ``start(x, law) -> |R|`` (prepare a level),
``step(x, law) -> (x, |R|, linear solves)`` (one iteration), a ``unit`` ("Newton iterations"),
``stall_reduction`` (the decrease below which an iteration at the floor counts as stalled),
``stagnation_window`` (None, or the iterations after which a best residual lowered by under 1% ends the
level unconverged: :data:`STAGNATION`; Picard's 500) and
``line_search_failed`` (True after a step whose line search found no decrease of its merit function:
:class:`~rheoflow.solvers.newton.Newton`; False for an iteration without one). On a coupled
system (a law with an extra field, ``system.coupled``) an iteration with ``predict(x, law, next_law) ->
(x, linear solves)`` (Newton's tangent predictor) moves the answer of each level towards the next before
it starts: there the drops of ``eps`` otherwise cost about seven damped Newton steps each (nonlocal
fluidity on the heap 36 x 80: 34 iterations without, 16 and 2 predictor solves with, the predictor's with
the factors of the level's last step). Single-field
systems start each level from the last answer, as measured fastest for them. Where the caller gives
the law between two levels, a level whose residual stalls is replaced by two half steps in log eps, from
the last converged answer (the iteration's ``restart(x, law)`` forgets the given-up level's state).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import NotConvergedError

SETTLED = 1e-3
"""The largest relative change ``|x_k - x_k-1| / |x_k|`` of a step that stalls beneath the round-off floor
and still ends its level converged. Where the residual is round-off, the Newton step is the measure of
the error left (Kelley, Solving Nonlinear Equations with Newton's Method, SIAM 2003, ch. 1: an
iteration is stopped on its step where the residual cannot be evaluated more precisely), and a blown-up
iterate's steps are as large as itself. Set halfway, on a log scale, between the two measured: at the
71 floor stops of the test suite at most 2.6e-8 (a heap 36 x 40), in the exact route's multiplier
updates on the dual mesh up to 1.9e-6 (heap 36 x 40 at 32.5 deg, rtol 1e-10: the penalised problem's
iterate jitters at its floor); the blown-up iterate of a scene with no steady flow: 1.0. At 1e-6 some
dual-mesh stalls were refused until a step happened to fall below it (heap at 32.5 deg, rtol 1e-10:
Q* moved by 1.3e-7 at random)."""
GROWTH, GROWTH_STEPS = 10.0, 3
"""An iterate whose norm grew by at least ``GROWTH`` at each of the last ``GROWTH_STEPS`` iterations
while the residual ended them no lower than it began them grows without bound: the level ends
unconverged (a saturating law on a 25 deg incline: |x| 0.32 -> 3.2e3 -> 3.5e8 -> 5.4e20, relative
residual 0.89 -> 0.91 -> 8.0 -> 7.0). A converging iteration that moves its iterate that much lowers
the residual on the way."""
FAILED_SEARCHES = 2
"""Successive steps whose line search found no decrease that end a level unconverged. One alone is
passed: the primal-dual dual variable restarts after it and the non-monotone reference moves, and in
the test suite every single failure (damped heap steps at 30-32.5 deg, relative residual ~1.5) was
followed by a step whose line search succeeded; the saturating law's blow-up failed twice in a row."""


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
    inserted: list = field(default_factory=list)  # levels the step control put in between (refine)
    stalled: bool = False  # ended unconverged by a stall or failed line searches (Verdict.refinable),
    # which a milder problem may mend


class Verdict:
    """The convergence rule of one level of the continuation, judged after every iteration.

    ``system`` gives the round-off floor, ``ref`` the norm of the driving forces (every residual here is
    relative to it), ``tol`` the level's tolerance, ``reduction`` the iteration's ``stall_reduction``.
    :meth:`first` (on the level's start) and :meth:`after` (after each iteration) return True
    (converged), False (ended unconverged, :attr:`message` says why) or None (go on)."""

    def __init__(self, rec, system, law, ref, tol, unit, reduction, x, r):
        self.rec, self.system, self.law, self.ref, self.tol = rec, system, law, ref, tol
        self.unit, self.reduction = unit, reduction
        self.start = r  # the level's first residual: no answer above it is excused by the floor ...
        self.start_floor = system.residual_floor(x, law) / ref  # ... unless it lay beneath its own floor
        self.residuals, self.norms = [r], [float(np.linalg.norm(x))]
        self.message = ""
        self.failed_searches = 0
        self.refinable = False
        """Set where the level ends in a way a smaller step in eps may mend: its line search failed twice
        here, or its best residual stalled (:func:`_level`). NGF on the heap at 30 deg from rest at 1e-2
        sqrt(g/d) (the shipped continuation's first level) failed by line search after 15 iterations;
        from 1e-1 it converges in 16."""

    def first(self, r) -> bool | None:
        """The verdict on the level's start, of relative residual ``r``."""
        if not math.isfinite(r):
            self.message = f"non-finite residual ({r}) after {self.rec.iterations} {self.unit}"
            return False
        return True if r <= self.tol else None

    def after(self, x, x_before, r, searched_out) -> bool | None:
        """The verdict on the iterate ``x`` (from ``x_before``) of relative residual ``r``; ``searched_out``:
        the step's line search found no decrease."""
        self.residuals.append(r)
        self.norms.append(float(np.linalg.norm(x)))
        if not math.isfinite(r) or r <= self.tol:
            return self.first(r)
        if self.diverging():
            return False
        if self.at_floor(x, x_before, searched_out):
            return True
        self.failed_searches = self.failed_searches + 1 if searched_out else 0
        if self.failed_searches >= FAILED_SEARCHES:
            self.refinable = True
            self.message = (f"the line search found no step that reduces the residual ({r:.2e}) at "
                            f"{self.failed_searches} successive {self.unit}")
            return False
        return None

    def diverging(self) -> bool:
        """True where the iterate's norm grew by ``GROWTH`` or more at each of the last ``GROWTH_STEPS``
        iterations while the residual ended them no lower than it began them (it may fluctuate on the
        way: a blown-up iterate's does) and no lower than at rest (relative residual 1: the iterate
        balances the forces no better than ``u = 0``). An iterate that grows from next to nothing
        towards a small answer is not that: the P1 exact heap at 20.95 deg, 72 x 80, grew 3.7e-9 ->
        3.7e-4 m/s at relative residuals of 1.5e-3 -> 3.6e-2 on its first penalty level."""
        n, r = self.norms[-GROWTH_STEPS - 1:], self.residuals[-GROWTH_STEPS - 1:]
        if len(n) <= GROWTH_STEPS or not all(a > 0 and b >= GROWTH * a for a, b in zip(n, n[1:])) or \
                r[-1] < r[0] or r[-1] < 1.0:
            return False
        self.message = (f"the iterate grows without bound (its norm {n[0]:.2e} -> {n[-1]:.2e} over the last "
                        f"{GROWTH_STEPS} {self.unit}, relative residual {r[0]:.2e} -> {r[-1]:.2e}): these "
                        f"physics may have no steady solution")
        return True

    def at_floor(self, x, x_before, searched_out) -> bool:
        """True where the residual is as small as the arithmetic allows and the answer is settled. The
        residual no longer falls (above ``reduction`` times the last: half for Newton, whose steps
        square it; no decrease at all for a linearly converging Picard) and lies beneath the round-off
        floor; and, since that floor grows with |x| (a blown-up iterate lies beneath its own), also:
        the residual is not above the level's start (where that start lay above the floor), did not
        rise at each of the last two iterations to more than twice where it was, the step's line
        search succeeded, and the step changed the iterate by at most ``SETTLED`` of its norm. No bound
        on the floor itself: the exact route's path following stops its levels at floors of 0.01 to 31
        times the driving forces (eps 1e-15 sqrt(g/d), Bingham film 100 to 1600 cells), on settled
        iterates that the multiplier updates then take as their start."""
        r, before = self.residuals[-1], self.residuals[-2]
        self.rec.floor = floor = self.system.residual_floor(x, self.law) / self.ref
        if not (r <= floor and r > self.reduction * before):
            return False
        # rose twice in a row to more than twice where it was: a trend, not round-off's scatter
        rising = len(self.residuals) > 2 and r > before > self.residuals[-3] and r > 2 * self.residuals[-3]
        # above a start that was itself above the floor (a level that starts beneath the floor, e.g. a
        # multiplier update from a settled answer, has nothing better to return to)
        above_start = self.start < r and self.start > self.start_floor
        moved = float(np.linalg.norm(x - x_before))
        if above_start or rising or searched_out or moved > SETTLED * self.norms[-1]:
            return False
        self.rec.floor_limited = True
        return True


def continuation(system, levels, x, iteration, rtol, level_rtol, max_iterations,
                 progress=None, between=None, stall_window=None) -> tuple[np.ndarray, Record]:
    """Solve on each rheology of ``levels`` in turn (the last is the target) with ``iteration``.
    ``progress(level, levels, residual, tolerance, record, law)`` is called after every iteration.

    With ``between(law_a, law_b) -> law`` (the law halfway from one level to the next, in log eps; with
    ``law_a`` None, a level above ``law_b``) the step is controlled: a level whose best residual stalls
    (the iteration's ``stall_window``: Newton's; None for Picard, which converges linearly) or whose line
    search fails (:attr:`Verdict.refinable`) is given up, the iteration goes back to the last converged answer
    (or the start) and a level halfway (before the first: above it) is put in before it, at most
    :data:`REFINEMENTS` times in all; ``record.inserted`` lists them (docs/numerics.md, "Continuation
    step control"). Without ``between``, ``stall_window`` ends a level after that many iterations
    without its best residual halving, unconverged with ``record.stalled`` set (as a level whose line
    search failed), for the caller to mend (the exact route's milder penalty)."""
    rec = Record()
    levels = list(levels)
    ref = system.reference_norm(levels[0])
    predict = iteration.predict if system.coupled else None
    k, done_x = 0, x
    while k < len(levels):
        law = levels[k]
        tol = rtol if k == len(levels) - 1 else max(rtol, level_rtol)
        report = (lambda r, rec, k=k, tol=tol, n=len(levels), law=law: progress(k, n, r, tol, rec, law)) \
            if progress else None
        window = (iteration.stall_window if len(rec.inserted) < REFINEMENTS else None) if between is not None \
            else stall_window
        try:
            if k > 0 and predict is not None:
                x, solves = predict(x, levels[k - 1], law)
                rec.linear_solves += solves
            iteration.goal = tol * ref
            x, converged, refinable = _level(system, law, x, iteration, rec, ref, tol, max_iterations, report,
                                             window)
        except NotConvergedError as exc:  # a linear solver that gave up
            rec.message = str(exc)
            return x, rec
        if not converged and window and refinable and between is not None:
            # halfway from the last converged level; before the first, a level a hundredfold above it
            levels.insert(k, between(levels[k - 1] if k else None, law))
            rec.inserted.append(levels[k])
            rec.message = ""
            x = done_x  # from the last converged level's answer (or the start), and its state
            iteration.restart(x, levels[k - 1] if k else levels[0])
            continue
        if not converged:
            rec.stalled = refinable
            return x, rec
        done_x, k = x, k + 1
    if not np.all(np.isfinite(x)):
        rec.message = "the iteration produced non-finite values"
        return x, rec
    rec.converged = True
    rec.floor = system.residual_floor(x, levels[-1]) / ref
    return x, rec


STAGNATION = 0.99
"""An iteration with a ``stagnation_window`` (Picard: 500 sweeps) ends its level unconverged where the
best residual of the last window is above ``STAGNATION`` times the best before it: it is not converging.
Picard on a plugin yield-stress law on the incline once swept at relative residual 1.00 for all its 20,000 sweeps
(341 s); a Picard sweep that converges linearly at even 0.9999 per sweep gains 5% in 500."""
REFINEMENTS = 6
"""Levels the step control may put in, in all (a hundredfold step halved three times is 1.8-fold)."""


def _level(system, law, x, iteration, rec, ref, tol, max_iterations, report, window=None):
    """Iterate on one level until its :class:`Verdict` is given; returns ``(x, converged, refinable)``, the
    reason in ``rec.message`` where not converged. With ``window``, a level whose best residual has not
    halved over the last ``window`` iterations ends too, refinable (the step control of :func:`continuation`): the
    best, not the last, since across a non-smooth regularisation's kink (the cap) the residual rises and
    plateaus for some steps on its way down."""
    r = iteration.start(x, law) / ref
    verdict = Verdict(rec, system, law, ref, tol, iteration.unit, iteration.stall_reduction, x, r)
    done = verdict.first(r)
    while done is None:
        if rec.iterations >= max_iterations:
            verdict.message = f"no convergence in {max_iterations} {iteration.unit} (residual {r:.2e})"
            done = False
            break
        x_before = x
        x, r_abs, solves = iteration.step(x, law)
        r = r_abs / ref
        rec.iterations += 1
        rec.linear_solves += solves
        rec.history.append(r)
        if report:
            report(r, rec)
        done = verdict.after(x, x_before, r, iteration.line_search_failed)
        seen = verdict.residuals
        if done is None and window and len(seen) > window and min(seen[-window:]) > 0.5 * min(seen[:-window]):
            verdict.message = (f"stalled: the level's best residual fell less than half in {window} "
                               f"{iteration.unit} ({min(seen):.2e})")
            verdict.refinable, done = True, False
        stagnant = iteration.stagnation_window
        if done is None and stagnant and len(seen) > stagnant and \
                min(seen[-stagnant:]) > STAGNATION * min(seen[:-stagnant]):
            verdict.message = (f"stalled: the best residual ({min(seen):.2e}) fell by less than "
                               f"{100 * (1 - STAGNATION):.0f}% in the last {stagnant} {iteration.unit}; this "
                               "iteration does not converge here (try solver.strategy: newton)")
            done = False
    if not done:
        rec.message = verdict.message
    return x, done, verdict.refinable
