"""Newton's method with backtracking line search and continuation in the regularisation scale.

For each scale ``eps_k`` of a decreasing schedule (a few large steps, e.g. 1e-1, 1e-3, 1e-5, target,
in units of sqrt(g/d)), solve ``R(u; eps_k) = 0`` from the previous level's answer:

    J(u) du = -R(u),    u <- u + alpha du,

with ``alpha`` halved until the Armijo condition ``|R(u + alpha du)| <= (1 - 1e-4 alpha) |R(u)|``
holds (Dennis & Schnabel, Numerical Methods for Unconstrained Optimization, 1983, sect. 6.3).
Intermediate levels stop at a loose tolerance; the last at ``rtol``. Convergence is measured by the
relative residual ``|R|_2 / |R_ref|_2``, ``R_ref`` the residual of ``u = 0`` (the driving forces).
Linear systems are factorised by SuperLU with the ``MMD_AT_PLUS_A`` ordering, which suits these
structurally symmetric matrices better than the default COLAMD (physics.md section 9).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

PERMC_SPEC = "MMD_AT_PLUS_A"
LINEAR_SOLVER = f"scipy.sparse.linalg.splu (SuperLU, permc_spec={PERMC_SPEC})"


@dataclass
class Record:
    """What an iteration cost: nonlinear iterations, linear solves, residual after each iteration."""

    iterations: int = 0
    linear_solves: int = 0
    history: list = field(default_factory=list)
    converged: bool = False
    message: str = ""


def reference_norm(disc, rheology) -> float:
    return max(np.linalg.norm(disc.residual(np.zeros(len(disc.volumes)), rheology)), 1e-300)


def solve_lu(J, rhs):
    return spla.splu(J, permc_spec=PERMC_SPEC).solve(rhs)


def newton(disc, levels, u, rtol, level_rtol, max_iterations, line_search=True) -> tuple[np.ndarray, Record]:
    """Solve on each rheology of ``levels`` in turn (the last is the target)."""
    rec = Record()
    ref = reference_norm(disc, levels[0])
    for k, law in enumerate(levels):
        tol = rtol if k == len(levels) - 1 else max(rtol, level_rtol)
        R, J = disc.residual_and_jacobian(u, law)
        r = np.linalg.norm(R) / ref
        while r > tol:
            if rec.iterations >= max_iterations:
                rec.message = f"no convergence in {max_iterations} Newton iterations (residual {r:.2e})"
                return u, rec
            du = solve_lu(J, -R)
            rec.linear_solves += 1
            alpha = 1.0
            while True:
                trial = u + alpha * du
                r_trial = np.linalg.norm(disc.residual(trial, law)) / ref
                if not line_search or r_trial <= (1 - 1e-4 * alpha) * r or alpha < 1e-6:
                    break
                alpha *= 0.5
            u = trial
            R, J = disc.residual_and_jacobian(u, law)
            r = np.linalg.norm(R) / ref
            rec.iterations += 1
            rec.history.append(r)
    rec.converged = True
    return u, rec
