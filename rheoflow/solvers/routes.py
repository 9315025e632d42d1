"""The two iterations of the regularised steady problem, as objects the FiPy steady solver composes
(docs/numerics.md, "Routes and options"): :class:`NewtonRoute` (``solver.strategy: newton``) and
:class:`PicardRoute` (``strategy: picard``). Each owns its options, builds its iteration, runs the
continuation in eps (or, for Newton, the grid sequence) and says afterwards what it used; the exact
solve (``rheology.regularization.kind: none``) is :mod:`rheoflow.solvers.exact`.
"""
from __future__ import annotations

import math

from ..errors import ConfigError
from .base import linear_solver
from .continuation import continuation


class Route:
    """``prepare(x0, previous, law) -> x0`` (the start, moved by what is known of a nearby answer),
    ``run(levels, x0, started, progress) -> (system, x, record, grids)``, ``settings(grids, record)``
    (the result's attrs that say what ran) and ``kept`` (what a re-solve on this grid may reuse)."""

    default_iterations = 200
    sequencing = False
    kept = None

    def __init__(self, problem, system, params):
        self.problem, self.system, self.p = problem, system, params

    @property
    def max_iterations(self) -> int:
        return self.p.max_iterations or self.default_iterations

    def prepare(self, x0, previous, law):
        return x0

    def run(self, levels, x0, started, progress):
        p = self.p
        x, rec = continuation(self.system, levels, x0, self.iteration, p.rtol, p.level_rtol, self.max_iterations,
                              progress=progress, between=halfway)
        return self.system, x, rec, []


class NewtonRoute(Route):
    """Newton with the primal or primal-dual Jacobian (``solver.linearization``), the linear solver
    ``solver.linear_solver`` (or the one a re-solve on this grid kept), nonlinear elimination
    (``solver.elimination``) and grid sequencing (``solver.sequencing``); from a nearby answer (a
    re-solve) the dual variable is warm-started and a tangent predictor moves the start."""

    def __init__(self, problem, system, params, linear=None):
        from .newton import PrimalDual

        super().__init__(problem, system, params)
        # yield-stress flows converge in about half the steps with the primal-dual Jacobian (heap
        # 36 x 80: 51 -> 35 linear solves; Bingham film: 50 -> 25; static incline: 40 -> 24)
        applies = PrimalDual.applies(problem)
        if params.linearization == "primal_dual" and not applies:
            raise ConfigError(f"solver.linearization: primal_dual needs a yield-stress law with a regularisation "
                              f"on a single-field problem; {problem.rheology.name} here is not one")
        self.linearization = system.primal_dual() if applies and params.linearization != "primal" else None
        self.linear = linear or linear_solver(params.linear_solver)
        self.predicted = False
        # on either discretisation: P1's dual variable is carried from grid to grid like FV's (heap
        # 144 x 160: 1.2 s sequenced, 2.9 s direct, the same answer to 3e-14)
        self.sequencing = params.sequencing is True or (params.sequencing == "auto"
                                                        and sequencing_pays(problem, system))

    def prepare(self, x0, previous, law):
        if previous is not None:
            if self.linearization is not None:
                self.linearization.warm(x0, previous)
            x0 = tangent_predictor(self.system, self.linear, x0, previous, law)  # heap 72 x 80, eps/10: 7
            # Newton steps after it instead of 10
        self.predicted = previous is not None
        self.iteration = self._newton(self.system, self.linearization)
        # a re-solve starts from a converged neighbour: inexact from its first step (heap 576 x 640: no
        # SuperLU factorisation in the estimate, whose peak memory it set, 874 against 759 MiB)
        self.iteration.near = self.predicted
        return x0

    def _newton(self, system, linearization):
        from .newton import Newton

        newton = Newton(system, self.linear, self.p.line_search, linearization)
        newton.eliminate(self.p.elimination)
        return newton

    def _grid(self, grid):
        """The system and its Newton iteration on one grid of the sequence."""
        from .build import discrete_system

        if grid is self.problem:
            return self.system, self.iteration
        system = discrete_system(grid, self.p.discretization)
        return system, self._newton(system, self.linearization and system.primal_dual())

    def run(self, levels, x0, started, progress):
        from .sequencing import sequenced

        if not self.sequencing:
            return super().run(levels, x0, started, progress)
        p = self.p
        return sequenced(self.problem, levels, x0 if started else None, self._grid, p.rtol, self.max_iterations,
                         p.sequencing_coarsest, 8, p.level_rtol, progress=progress, between=halfway)

    def settings(self, system, grids, rec) -> dict:
        rec.linear_solves += int(self.predicted)  # the predictor's solve
        elimination = self.iteration.elimination
        local = sum(g["local"] for g in grids) if grids else (elimination.iterations if elimination else 0)
        if not system.coupled:
            self.kept = (system, self.linear)  # for a re-solve on this grid (FipySteady._reused)
        return {"linear_solver": self.linear.describe(),
                "newton_linearization": self.linearization.name if self.linearization else "primal (exact Jacobian)",
                "newton_line_search": self.iteration.search.name,
                "sequencing": sequence_text(grids),
                "nonlinear_elimination": (f"{local} local Newton steps on the residual's support "
                                          f"(rheoflow.solvers.elimination)" if local else "off")}


def refuse_picard(law: str, coordinates: str, coupled: bool) -> None:
    """Picard solves Cartesian single-field problems only (checked at validation, from the scene's
    declared coordinates: :meth:`rheoflow.solvers.fipy_steady.FipySteady.check_config`, and here)."""
    if coupled or coordinates != "cartesian":
        what = "coupled fields (a law with fields of its own)" if coupled else f"{coordinates} coordinates"
        raise ConfigError(f"solver.strategy: picard solves Cartesian single-field problems; {law} on {what} "
                          "needs strategy: newton")


class PicardRoute(Route):
    """Fixed-point viscosity on FiPy's DiffusionTerm (:mod:`rheoflow.solvers.picard`), Cartesian
    single-field problems only."""

    default_iterations = 20000

    def __init__(self, problem, system, params):
        from .picard import Picard

        super().__init__(problem, system, params)
        refuse_picard(problem.rheology.name, problem.coordinates.name, system.coupled)
        self.iteration = Picard(system)

    def settings(self, system, grids, rec) -> dict:
        from .picard import LINEAR_SOLVER

        return {"linear_solver": LINEAR_SOLVER, "sequencing": sequence_text(grids)}


def halfway(law, next_law):
    """The law halfway in log eps from one continuation level to the next (the step control of
    :func:`~rheoflow.solvers.continuation.continuation`); before the first (``law`` None), the law at
    a hundredfold its eps."""
    if law is None:
        return next_law.with_eps(100 * next_law.regularization.eps)
    return law.with_eps(math.sqrt(law.regularization.eps * next_law.regularization.eps))


def sequence_text(grids) -> str:
    """The ``sequencing`` attr: per grid of the sequence its Newton (and local) iterations, or off."""
    return ", ".join(f"{'x'.join(map(str, g['shape']))}: {g['iterations']} iterations"
                     + (f" (+{g['local']} local)" if g["local"] else "") for g in grids) if grids else "off"


SEQUENCING_FROM = 10000  # cells; measured on the heap: 2,880 cells 0.61 s direct vs 0.72 s sequenced, 11,520 cells 2.93 vs 2.25 s


def sequencing_pays(problem, system) -> bool:
    """``solver.sequencing: auto``: where it was measured to pay, a 2-D Cartesian single-field problem
    (the heap) of at least ``SEQUENCING_FROM`` cells. Not on cylindrical grids (the split-bottom cell at
    240 x 96 no longer converges in 200 Newton steps sequenced, 37 direct) nor coupled fields."""
    return (problem.dimension == 2 and problem.coordinates.name == "cartesian" and not system.coupled
            and system.n_cells >= SEQUENCING_FROM)


def tangent_predictor(system, linear, x, previous, law):
    """``x + (eps - eps_prev) dx/deps`` from the converged ``x`` of ``previous`` (``law`` at another eps):
    ``J dx/deps = -dR/deps``, the derivative by a difference in eps at fixed ``x``. Creep in a rigid zone
    is linear in eps, so this predicts it; one linear solve, inexact (to ``PREDICTOR_FORCING``) where
    the linear solver takes a forcing term: a prediction needs no more, and an exact one was a SuperLU
    factorisation beside the Cholesky factor (heap 576 x 640: the estimate's peak 649 -> 728 MiB)."""
    e0, e1 = previous.regularization.eps, law.regularization.eps
    h = 1e-4 * e0
    R, J = system.residual_and_jacobian(x, previous)
    dR = (system.residual(x, previous.with_eps(e0 + h)) - R) / h
    inexact = linear.takes_forcing(J)
    if inexact:
        linear.forcing = PREDICTOR_FORCING
    try:
        return x - (e1 - e0) * linear.solve(J, dR)
    finally:
        if inexact:
            linear.forcing = None


PREDICTOR_FORCING = 1e-4
