"""FiPy finite-volume steady solver (the default backend, ``solver.backend: fipy``).

FiPy provides the mesh (Grid1D / Grid2D, graded where the geometry asks), the variables, the
boundary constraints and, for the Picard baseline, the terms and linear solver.
Strategies (``solver.strategy``):

- ``newton`` (default): exact (block) Jacobian of the regularised discrete system assembled from FiPy's
  mesh connectivity (:mod:`rheoflow.solvers.operators`, :mod:`rheoflow.solvers.system`), non-monotone
  line search (:mod:`rheoflow.solvers.newton`), linear systems by ``solver.linear_solver``
  (:mod:`rheoflow.solvers.linear`).
- ``picard``: fixed-point viscosity on FiPy's DiffusionTerm (:mod:`rheoflow.solvers.picard`).

Both run in one continuation loop in the regularisation scale (:mod:`rheoflow.solvers.continuation`)
and return through one result builder (:mod:`rheoflow.solvers.results`).
``rheology.regularization.kind: none`` on a yield-stress law is the exact solve of
:mod:`rheoflow.solvers.exact` (Newton only).
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..errors import ConfigError
from ..problem import Problem
from ..result import Result
from ..schema import Int, StrictModel
from .base import Cells, CellsField, LinearSolverField, ThreadsField, Solver, linear_solver
from .elimination import FROM as ELIMINATION_FROM


SEQUENCING_FROM = 10000  # cells; measured on the heap: 2,880 cells 0.61 s direct vs 0.72 s sequenced, 11,520 cells 2.93 vs 2.25 s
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


class FipyParams(StrictModel):
    strategy: Literal["newton", "picard"] = Field("newton", description="nonlinear iteration")
    cells: Cells = CellsField
    rtol: float = Field(1e-10, gt=0, lt=1, description="relative residual |R|/|R(u=0)| to reach")
    level_rtol: float = Field(1e-4, gt=0, lt=1,
                              description="relative residual at the intermediate continuation levels")
    max_iterations: Int | None = Field(None, gt=0,
                                       description="nonlinear iterations allowed (default 200 Newton, 20000 Picard)")
    continuation: list[float] | None = Field(
        None, description="regularisation scales before the target, in units of sqrt(g/d), decreasing; "
                          "default: 1e-1, 1e-3, 1e-5, ... above the target")
    line_search: bool = Field(True, description="backtracking line search in Newton")
    progress: bool = Field(True, description="progress line on stderr (only when it is a terminal)")
    linearization: Literal["auto", "primal", "primal_dual"] = Field(
        "auto", description="Newton Jacobian: primal (exact), primal_dual (yield stress as a dual face "
                            "variable), auto = primal_dual for regularised yield-stress laws")
    linear_solver: str = LinearSolverField
    sequencing: bool | Literal["auto"] = Field(
        "auto", description="grid sequencing (rheoflow.solvers.sequencing): the continuation on coarse grids, "
                            "then Newton at the target scale on each finer grid from the interpolated answer "
                            f"(true/false); auto = on for Newton on 2-D Cartesian single-field grids of at least "
                            f"{SEQUENCING_FROM} cells")
    sequencing_coarsest: int = Field(16, ge=2, description="cells per axis of the coarsest sequencing grid")
    discretization: Literal["fv", "p1_dual"] = Field(
        "fv", description="the discrete problem: fv = cell-centred finite volumes on the FiPy grid (every "
                          "route); p1_dual = P1 elements on the dual triangulation of a 2-D grid's cell "
                          "centres (the exact yield-stress solve, rheology.regularization.kind: none); "
                          "recorded in every result, never switched by the run (docs/numerics.md)")
    elimination: bool | Literal["auto"] = Field(
        "auto", description="nonlinear elimination (rheoflow.solvers.elimination): local Newton steps on the "
                            "residual's support before each global step (true/false); auto = on for the "
                            "primal-dual Newton on Cartesian single-field grids without Robin sides of at "
                            f"least {ELIMINATION_FROM} cells")
    regularization_error_method: Literal["auto", "tangent", "resolve"] = Field(
        "auto", description="how the regularisation error is estimated (docs/physics.md 4a): resolve = "
                            "re-solves at eps/10, ...; tangent = one linear solve predicting eps/10, the "
                            "re-solves where its estimate exceeds 1e-2 or the law has extra fields; auto = "
                            "tangent from 100,000 cells (drivers.regularization_error.TANGENT_FROM), else "
                            "resolve")
    threads: int | None = ThreadsField
    regularization_error: bool = Field(
        True, description="estimate the error the regularisation causes in the scene's main observable "
                          "(re-solves at eps/10, ...; docs/physics.md 4a) and warn above 1e-2")

    @model_validator(mode="after")
    def _decreasing(self):
        c = self.continuation
        if c is not None and (any(x <= 0 for x in c) or any(a <= b for a, b in zip(c, c[1:]))):
            raise ValueError(f"continuation scales must be positive and decreasing, got {c}")
        return self


def sequencing_pays(problem, system) -> bool:
    """``solver.sequencing: auto``: where it was measured to pay, a 2-D Cartesian single-field problem
    (the heap) of at least ``SEQUENCING_FROM`` cells. Not on cylindrical grids (the split-bottom cell at
    240 x 96 no longer converges in 200 Newton steps sequenced, 37 direct) nor coupled fields."""
    return (problem.dimension == 2 and problem.coordinates.name == "cartesian" and not system.coupled
            and system.n_cells >= SEQUENCING_FROM)


def continuation_schedule(target: float, scales: list[float] | None) -> list[float]:
    """Scales (units of sqrt(g/d)) from large to the target."""
    if scales is None:
        scales = [10.0**-k for k in range(1, 17, 2)]
    return [s for s in scales if s > target] + [target]


class FipySteady(Solver):
    """FiPy finite-volume steady solver with Newton (default) or Picard iteration."""

    Params = FipyParams

    @classmethod
    def check_config(cls, config) -> None:
        """The options each route uses, and the combinations refused (:mod:`rheoflow.solvers.options`)."""
        from .options import check

        check(config.solver.params, config.rheology.cls.needs_regularization, config.regularization.kind,
              len(config.cells()), config.geometry.name)

    def solve(self, problem: Problem, initial: np.ndarray | None = None) -> Result:
        return self._solve(problem, initial, self.params)

    def resolve(self, problem: Problem, initial: np.ndarray, previous=None, fields=None) -> Result:
        """One level at the problem's own scale from a nearby converged ``initial``: no continuation,
        no progress line (the regularisation-error estimate's re-solve). ``previous``, the law
        ``initial`` solves, gives the primal-dual iteration its dual variable (the yield stress, nearly
        independent of eps where the velocity is not; without it Newton crawls through the first steps
        after a drop in eps: heap 72 x 80, eps/10, 13 Newton steps instead of 10), and a tangent
        predictor moves ``initial`` to first order in eps (:func:`tangent_predictor`: 10 -> 7 steps).
        Newton, with the primal-dual Jacobian where it applies, whatever the configured strategy:
        Picard would need hundreds of sweeps, the primal Jacobian 200 steps, for this one level."""
        quiet = self.params.model_copy(update={"continuation": [], "progress": False, "strategy": "newton",
                                               "linearization": "auto", "sequencing": False})
        return self._solve(problem, initial, quiet, previous, fields, reuse=True)

    def predict(self, problem: Problem, initial: np.ndarray, previous) -> Result:
        """The first-order prediction of the answer at ``problem``'s eps from the converged ``initial`` of
        ``previous`` (the same law at another eps): one linear solve (:func:`tangent_predictor`), no
        Newton step; on the system and linear solver of the last solve where it is the same grid. The
        regularisation-error estimate's first try on large grids (rheoflow.drivers.regularization_error),
        where a re-solve's Newton steps cost as much as the finest grid's own."""
        from .continuation import Record
        from .results import build_result, to_fipy_order

        start = time.perf_counter()
        reused = self._reused(problem)
        system, linear = reused if reused else (build_system(problem), linear_solver(self.params.linear_solver))
        q0 = system.momentum.from_velocity(to_fipy_order(np.asarray(initial, float)))
        x = tangent_predictor(system, linear, system.initial(q0, problem.rheology), previous, problem.rheology)
        rec = Record(linear_solves=1, converged=True)
        result = build_result(system, x, rec, {"solver": self.name, "strategy": "tangent prediction in eps",
                                               "discretization": "fv",
                                               "linear_solver": linear.describe(),
                                               "message": "first-order prediction in eps (one linear solve)"})
        result.wall_time_s = time.perf_counter() - start
        return result

    def _reused(self, problem):
        """The system and linear solver of the last solve where ``problem`` is the same grid and
        boundaries under another law (the re-solve of the regularisation-error estimate), else None.
        Single-field only (a coupled system fixes its row scales at its first state). Reused, the
        system's operators and Jacobian pattern and the linear solver's fill-reducing ordering are not
        built again (heap 1000 x 1000: about 1.1 GB of transient memory for the build)."""
        kept = getattr(self, "_kept", None)
        if kept is None or problem.equations:
            return None
        system, linear = kept
        old = system.problem
        same = all(getattr(old, f.name) is getattr(problem, f.name) for f in dataclasses.fields(problem)
                   if f.name not in ("rheology", "notes", "observables", "exact"))
        if not same or old.rheology.needs_regularization != problem.rheology.needs_regularization:
            return None
        system.problem = problem
        return system, linear

    def _solve(self, problem, initial, p, previous=None, fields=None, reuse=False) -> Result:
        from ..progress import ProgressBar
        from .continuation import continuation
        from .newton import Newton, PrimalDual
        from .picard import LINEAR_SOLVER as PICARD_LU, Picard
        from .results import build_result, to_fipy_order
        from .sequencing import sequenced

        start = time.perf_counter()
        reused = self._reused(problem) if reuse else None
        self._kept = None
        system = reused[0] if reused else build_system(problem)
        law = problem.rheology
        reg = law.regularization
        if reg.kind == "none" and law.needs_regularization:  # a yield-stress law, solved exactly
            return self._solve_exact(problem, system, initial, start)
        if reg.kind == "none":
            levels, scales = [law], []
        else:
            rate = problem.material.shear_rate_scale
            scales = continuation_schedule(reg.eps / rate, p.continuation)
            levels = [law.with_eps(s * rate) for s in scales]
        q0 = None if initial is None else system.momentum.from_velocity(to_fipy_order(np.asarray(initial, float)))
        x0 = system.initial(q0, law, None if fields is None or q0 is None else
                            {k: to_fipy_order(np.asarray(v, float)) for k, v in fields.items()})
        linearization, predicted = None, False
        if p.strategy == "newton":
            # yield-stress flows converge in about half the steps with the primal-dual Jacobian (heap
            # 36 x 80: 51 -> 35 linear solves; Bingham film: 50 -> 25; static incline: 40 -> 24)
            applies = PrimalDual.applies(problem)
            if p.linearization == "primal_dual" and not applies:
                raise ConfigError(f"solver.linearization: primal_dual needs a yield-stress law with a "
                                  f"regularisation on a single-field problem; {law.name} here is not one")
            if applies and p.linearization != "primal":
                linearization = PrimalDual(system.momentum)
                if previous is not None and q0 is not None:
                    linearization.warm(x0, previous)
            linear = reused[1] if reused else linear_solver(p.linear_solver)
            predicted = previous is not None and q0 is not None
            if predicted:  # heap 72 x 80, eps/10: 7 Newton steps after it instead of 10
                x0 = tangent_predictor(system, linear, x0, previous, law)
            iteration = Newton(system, linear, p.line_search, linearization)
            iteration.eliminate(p.elimination)
            # a re-solve starts from a converged neighbour: inexact from its first step (heap 576 x 640:
            # no SuperLU factorisation in the estimate, whose peak memory it set, 874 against 759 MiB)
            iteration.near = predicted
            sequencing = p.sequencing is True or (p.sequencing == "auto" and sequencing_pays(problem, system))
            settings = {"linear_solver": linear.describe(),
                        "newton_linearization": linearization.name if linearization else "primal (exact Jacobian)"}
            max_iterations = p.max_iterations or 200
        else:
            if system.coupled or problem.coordinates.name != "cartesian":
                raise ConfigError(f"solver.strategy: picard solves Cartesian single-field problems; {law.name} "
                                  f"on {problem.coordinates.name} coordinates needs strategy: newton")
            iteration = Picard(system)
            sequencing = False
            settings = {"linear_solver": PICARD_LU}
            max_iterations = p.max_iterations or 20000
        with ProgressBar(len(levels), label=f"rheoflow {p.strategy}",
                         enabled=None if p.progress else False) as bar:
            if sequencing:
                def make(grid):  # the system and its Newton iteration on one grid of the hierarchy
                    if grid is problem:
                        return system, iteration
                    s = build_system(grid)
                    newton = Newton(s, linear, p.line_search, linearization and PrimalDual(s.momentum))
                    newton.eliminate(p.elimination)
                    return s, newton

                system, x, rec, grids = sequenced(problem, levels, None if initial is None else x0, make,
                                                  p.rtol, max_iterations, p.sequencing_coarsest,
                                                  8, p.level_rtol, progress=_reporter(bar, scales))
            else:
                x, rec = continuation(system, levels, x0, iteration, p.rtol, p.level_rtol, max_iterations,
                                      progress=_reporter(bar, scales))
                grids = []
        rec.linear_solves += int(predicted)  # the predictor's solve
        settings["sequencing"] = ", ".join(
            f"{'x'.join(map(str, g['shape']))}: {g['iterations']} iterations" + (f" (+{g['local']} local)" if g["local"] else "")
            for g in grids) if grids else "off"
        if p.strategy == "newton":  # after the solve: an automatic choice names what it used
            local = sum(g["local"] for g in grids) if grids else \
                (iteration.elimination.iterations if iteration.elimination else 0)
            settings["nonlinear_elimination"] = (f"{local} local Newton steps on the residual's support "
                                                 f"(rheoflow.solvers.elimination)" if local else "off")
            settings["linear_solver"] = linear.describe()
            if not system.coupled:
                self._kept = (system, linear)  # for a re-solve on this grid (_reused)
        result = build_result(system, x, rec, {
            "solver": self.name, "strategy": p.strategy, "discretization": "fv", "rtol": p.rtol,
            "level_rtol": p.level_rtol,
            "convergence_criterion": "relative residual |R|_2 / |R(u=0)|_2", **settings,
            "continuation_scales": np.asarray(scales, float), "residual_floor": rec.floor,
            "message": rec.message or ("converged to the round-off floor of the residual, above rtol"
                                       if rec.floor_limited else "converged")})
        result.wall_time_s = time.perf_counter() - start
        return result


    def _solve_exact(self, problem, system, initial, start):
        """``regularization.kind: none``: path following and multiplier updates (:mod:`rheoflow.solvers.exact`)."""
        from ..progress import ProgressBar
        from .exact import check_exact, exact_cell_fields, solve_exact
        from .results import field_units, from_fipy_order, to_fipy_order

        p = self.params
        check_exact(problem)
        disc = system.momentum
        law = problem.rheology
        x0 = (np.zeros(system.n_cells) if initial is None
              else disc.from_velocity(to_fipy_order(np.asarray(initial, float))))
        linear = linear_solver(p.linear_solver)
        with ProgressBar(1, label="rheoflow exact", enabled=None if p.progress else False) as bar:
            u, lam, strain, rec = solve_exact(system, law, x0, p.rtol, p.level_rtol, p.max_iterations or 200,
                                              linear, p.line_search, progress=_reporter(bar, []),
                                              discretization=p.discretization)
        fields = exact_cell_fields(problem, disc, u, lam, strain, p.discretization)
        message = rec.message or "converged"
        attrs = {"solver": self.name, "strategy": "exact", "discretization": p.discretization,
                 "rtol": p.rtol, "level_rtol": p.level_rtol,
                 "convergence_criterion": "relative residual |R|_2 / |R(u=0)|_2 and compatibility defect "
                                          "|A r (g - d)|_2 / |R(u=0)|_2",
                 "exact_method": rec.method, "linear_solver": linear.describe(), "linear_solves": rec.linear_solves,
                 "path_eps_per_s": getattr(rec, "path_eps", 0.0), "path_regularization_error": getattr(rec, "path_error", 0.0),
                 "penalty_scale": rec.penalty_scale, "multiplier_updates": rec.multiplier_updates,
                 "multiplier_newton_iterations": rec.multiplier_iterations,
                 "compatibility_defect": rec.defect if rec.defect is not None else float("nan"),
                 "residual_floor": rec.floor,
                 "coordinates": problem.coordinates.name, "regularization": "none (exact rigid zones)",
                 "regularization_kind": "none", "regularization_eps_per_s": 0.0,
                 "yielded_criterion": ("strain-rate support: a cell with a face (2-D: a triangle at its node) "
                                       "whose strain rate d is not zero"
                                       if rec.method == "multipliers" else
                                       "strain-rate support of the vanishing-regularisation limit: a cell with a "
                                       "face whose strain rate does not fall with eps"),
                 "message": message}
        result = Result(mesh={a.name: a.centres for a in problem.axes},
                        fields={k: from_fipy_order(v, problem.shape) for k, v in fields.items()},
                        converged=rec.converged, iterations=rec.iterations,
                        residual_history=np.asarray(rec.history, float), attrs=attrs, units=field_units(problem))
        result.wall_time_s = time.perf_counter() - start
        return result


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
    inexact = hasattr(linear, "takes_forcing") and linear.takes_forcing(J)
    if inexact:
        linear.forcing = PREDICTOR_FORCING
    try:
        return x - (e1 - e0) * linear.solve(J, dR)
    finally:
        if inexact:
            linear.forcing = None


PREDICTOR_FORCING = 1e-4


def _reporter(bar, scales):
    """Progress of a continuation: level k of n, and within it the residual's way down, on a log scale."""
    def report(k, n, r, tol, rec):
        done = min(1.0, max(0.0, math.log10(max(r, 1e-300)) / math.log10(tol))) if tol < 1 else 1.0
        eps = f"eps {scales[k]:.0e} sqrt(g/d), " if scales else ""
        bar.update(k + done, f"level {k + 1}/{n} ({eps}iteration {rec.iterations}, residual {r:.1e})")
    return report
