"""The line searches of the one Newton iteration (:class:`~rheoflow.solvers.newton.Newton`), as objects
(the pattern of PETSc's ``SNESLineSearch``; docs/numerics.md, "Newton").

- :class:`ResidualSearch` (``solver.line_search: true`` on the FV discretisation): non-monotone
  backtracking on the residual norm, ``|R(x + alpha dx)| <= (1 - 1e-4 alpha) |R|_ref`` with ``|R|_ref``
  the largest of the last ``MEMORY`` residuals (Grippo, Lampariello & Lucidi, SIAM J. Numer. Anal. 23,
  707 (1986); Dennis & Schnabel 1983, sect. 6.3); an inexact step (a forcing term) is taken whole where
  it lowers the residual, else solved again exactly and searched.
- :class:`EnergySearch` (the P1 dual-mesh problems, whose balance is minus the gradient of a convex
  energy: the exact solve's augmented Lagrangian, the regularised law's ``sum_T w_T Phi_eps(|g_T|) -
  f.u``): Armijo on that objective, backtracking to the minimum of the quadratic through ``E(0)``,
  ``E'(0) = R.dx`` and the rejected ``E(alpha)``; where energy differences drown in round-off, a step
  that lowers the residual norm is taken instead. The Newton direction of a convex energy is a descent
  direction, so full steps are mostly taken where a residual search sits damped (heap 72 x 80, exact,
  penalty 1e-4 sqrt(g/d): 84 iterations, 70 of them at |R| ~ 2, against 42).
- :class:`FullStep` (``solver.line_search: false``): the Newton step, undamped.

Each has ``start(newton, x, law)`` (a level begins at ``x``), ``search(newton, x, dx, law, inexact,
solves) -> (trial, alpha, solves)`` and ``takes_inexact`` (whether an inexact step may be searched).
"""
from __future__ import annotations

import numpy as np

MEMORY = 8  # residuals the non-monotone line search compares against


class FullStep:
    """No search: ``x + dx``."""

    name = "none (full Newton steps)"
    takes_inexact = True

    def start(self, newton, x, law) -> None:
        pass

    def search(self, newton, x, dx, law, inexact, solves):
        return newton.trial(x, dx, 1.0, law)[0], 1.0, solves


class ResidualSearch(FullStep):
    """Non-monotone backtracking on the residual norm (module docstring)."""

    name = f"non-monotone backtracking on |R| (memory {MEMORY})"

    def search(self, newton, x, dx, law, inexact, solves):
        r_merit = max(newton.recent[-MEMORY:])  # non-monotone reference (Grippo et al. 1986)
        if inexact:
            # an inexact step is taken whole if it lowers the residual (monotone); otherwise the step
            # is solved again exactly and line-searched as usual: on the heap's 1000 x 1000 finest
            # grid, inexact steps the non-monotone rule accepted wandered for 27 Newton steps (12 exact)
            trial, r_trial = newton.trial(x, dx, 1.0, law)
            if r_trial <= (1 - 1e-4) * newton.recent[-1]:
                return trial, 1.0, solves
            dx = newton.linear.solve(newton.J, -newton.R)  # exact: no forcing term
            newton.direction = dx
            solves += 1
        alpha = 1.0
        while True:
            trial, r_trial = newton.trial(x, dx, alpha, law)
            if r_trial <= (1 - 1e-4 * alpha) * r_merit:
                return trial, alpha, solves
            if alpha < 1e-6:  # no decrease along dx: the step is taken, and the continuation told
                newton.line_search_failed = True
                return trial, alpha, solves
            alpha *= 0.5


class EnergySearch(FullStep):
    """Armijo on the system's convex ``energy(x, law)`` (module docstring); exact steps only."""

    name = "Armijo on the convex energy (quadratic backtracking)"
    takes_inexact = False

    def start(self, newton, x, law) -> None:
        self.E = newton.system.energy(x, law)

    def search(self, newton, x, dx, law, inexact, solves):
        system = newton.system
        slope = -float(newton.R @ dx)  # dE/dalpha at 0 (< 0: -R is the gradient of E)
        r0, alpha = float(np.linalg.norm(newton.R)), 1.0
        noise = 1e-12 * (abs(self.E) + float(np.abs(system.op.force) @ np.abs(x)))
        while True:
            trial = x + alpha * dx
            E = system.energy(trial, law)
            if E <= self.E + 1e-4 * alpha * slope:
                break
            if alpha < 1e-8:
                newton.line_search_failed = True
                break
            if abs(alpha * slope) < noise and np.linalg.norm(system.residual(trial, law)) < r0:
                break  # the decrease is below the energy's round-off: judged by the residual
            # the minimum of the quadratic through E(0), E'(0) and E(alpha), kept in [0.1, 0.5] alpha
            curvature = E - self.E - alpha * slope
            alpha = min(max(-slope * alpha**2 / (2 * curvature), 0.1 * alpha), 0.5 * alpha)
        self.E = E
        return trial, alpha, solves


def line_search(setting, system):
    """The search of ``solver.line_search``: false = :class:`FullStep`; true = :class:`EnergySearch` on
    a system that has a convex energy (``variational``), else :class:`ResidualSearch`."""
    if not setting:
        return FullStep()
    return EnergySearch() if system.variational else ResidualSearch()
