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

from ..problem import Problem
from ..rheology.base import Rheology
from ..result import Result
from ..schema import Int, StrictModel
from .base import Cells, CellsField, LinearSolverField, LinearSolverName, ThreadsField, Solver, linear_solver
from .build import build_system, discrete_system
from .elimination import FROM as ELIMINATION_FROM
from .options import P1_UP_TO, chosen_discretization
from .routes import SEQUENCING_FROM, NewtonRoute, PicardRoute, tangent_predictor


class FipyParams(StrictModel):
    strategy: Literal["newton", "picard"] = Field("newton", description="nonlinear iteration")
    cells: Cells = CellsField
    rtol: float = Field(1e-10, gt=0, lt=1, description="relative residual |R|/|R(u=0)| to reach")
    level_rtol: float = Field(1e-4, gt=0, lt=1,
                              description="relative residual at the intermediate continuation levels")
    max_iterations: Int | None = Field(None, gt=0,
                                       description="nonlinear iterations allowed (default 200 Newton, 20000 Picard)")
    continuation: list[float] | None = Field(
        None, max_length=100, description="regularisation scales before the target, in units of sqrt(g/d), "
                                          "decreasing (at most 100); default: 1e-1, 1e-3, 1e-5, ... above the target")
    line_search: bool = Field(True, description="line search in Newton: on the FV discretisation non-monotone "
                                                "backtracking on |R|, on p1_dual Armijo on the convex energy "
                                                "(rheoflow.solvers.line_search; recorded as newton_line_search)")
    progress: bool = Field(True, description="progress on stderr: a bar on a terminal or in a Jupyter notebook, a line "
                           "every 10 s of a long run elsewhere (RHEOFLOW_PROGRESS=off|bar|notebook|lines|auto); "
                           "false: silent")
    linearization: Literal["auto", "primal", "primal_dual"] = Field(
        "auto", description="Newton Jacobian: primal (exact), primal_dual (yield stress as a dual face "
                            "variable), auto = primal_dual for regularised yield-stress laws")
    linear_solver: LinearSolverName = LinearSolverField
    sequencing: bool | Literal["auto"] = Field(
        "auto", description="grid sequencing (rheoflow.solvers.sequencing): the continuation on coarse grids, "
                            "then Newton at the target scale on each finer grid from the interpolated answer "
                            f"(true/false); auto = on for Newton on 2-D Cartesian single-field grids of at least "
                            f"{SEQUENCING_FROM} cells")
    sequencing_coarsest: Int = Field(16, ge=2, description="cells per axis of the coarsest sequencing grid")
    discretization: Literal["auto", "fv", "p1_dual"] = Field(
        "auto", description="the discrete problem: fv = cell-centred finite volumes on the FiPy grid (every "
                            "route); p1_dual = P1 elements on the dual triangulation of a 2-D grid's cell "
                            "centres (Newton, regularised or exact, single-field laws, walls and free sides); "
                            f"auto = p1_dual for a yield-stress law where it applies, up to {P1_UP_TO} cells, "
                            "else fv; the one used "
                            "and why recorded in every result, never switched by the run (docs/numerics.md, "
                            "'Routes and options'; docs/discretization.md)")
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


PICARD_UNDER_SEARCH = ("each of its tens of solves takes Picard's thousands of sweeps (the paper's heap at Q* = 15.2 "
                       "on 36 x 40 cells had not finished after 200 s; Newton answers it in seconds)")
"""Why Picard is refused under a driver's outer search (:attr:`rheoflow.drivers.base.Driver.search`)."""


def continuation_levels(law, rate, scales):
    """``(levels, scales)``: the law at each scale of the continuation (:func:`continuation_schedule`,
    in units of ``rate`` = sqrt(g/d)) down to its own eps; the law alone where it is not regularised."""
    reg = law.regularization
    if reg.kind == "none":
        return [law], []
    scales = continuation_schedule(reg.eps / rate, scales)
    return [law.with_eps(s * rate) for s in scales], scales


def _start(system, law, initial, fields):
    """``(x0, warm)``: the system's start from the velocity ``initial`` (and the extra ``fields``) in
    the problem's order, or its own start; ``warm`` where it came from ``initial``."""
    from .results import to_fipy_order

    q0 = None if initial is None else system.momentum.from_velocity(to_fipy_order(np.asarray(initial, float)))
    extra = None if fields is None or q0 is None else {k: to_fipy_order(np.asarray(v, float))
                                                       for k, v in fields.items()}
    return system.initial(q0, law, extra), q0 is not None


def continuation_schedule(target: float, scales: list[float] | None) -> list[float]:
    """Scales (units of sqrt(g/d)) from large to the target."""
    if scales is None:
        scales = [10.0**-k for k in range(1, 17, 2)]
    return [s for s in scales if s > target] + [target]


class FipySteady(Solver):
    """FiPy finite-volume steady solver with Newton (default) or Picard iteration."""

    Params = FipyParams

    def __init__(self, params):
        super().__init__(params)
        self._kept = None  # (system, linear solver) of the last solve, for a re-solve on its grid (_reused)
        self._plane = None  # (axes, unknowns) of the last in-plane answer, a re-solve's start (_solve_plane)

    @classmethod
    def check_config(cls, config) -> None:
        """The options each route uses, and the combinations refused (:mod:`rheoflow.solvers.options`)."""
        from .options import check

        check(config.solver.params, config.rheology.cls.needs_regularization, config.regularization.kind,
              len(config.cells()), config.geometry.name, in_plane=config.geometry.cls.in_plane)
        law = config.rheology.cls
        coupled = law.extra_fields is not Rheology.extra_fields
        if config.regularization.kind == "none" and law.needs_regularization:  # the exact routes' laws, antiplane
            from ..rheology.base import YieldStressLaw  # and in-plane alike
            from .exact import refuse_inexact

            refuse_inexact(config.rheology.name, issubclass(law, YieldStressLaw), coupled=coupled)
        if config.geometry.cls.in_plane:
            from .plane_fluidity import check_plane_law

            check_plane_law(config, coupled)
        if config.solver.params.strategy == "picard":
            from ..errors import ConfigError
            from .routes import refuse_picard

            scene = config.geometry.cls(config.geometry.params, config.material)
            search = scene.driver(cls(config.solver.params)).search
            if search:
                raise ConfigError(f"solver.strategy: picard is refused under {search}: {PICARD_UNDER_SEARCH}; "
                                  "use strategy: newton")
            refuse_picard(config.rheology.name, scene.coordinates, coupled=coupled)

    def solve(self, problem: Problem, initial: np.ndarray | None = None) -> Result:
        return self._solve(problem, initial, self.params)

    def discretization(self, problem: Problem) -> tuple[str, str]:
        """``solver.discretization`` for ``problem``, ``auto`` resolved (:func:`chosen_discretization`)."""
        return chosen_discretization(self.params, problem)

    def resolve(self, problem: Problem, initial: np.ndarray, previous=None, fields=None) -> Result:
        """One level at the problem's own scale from a nearby converged ``initial``: no continuation,
        no progress line (the regularisation-error estimate's re-solve). ``previous``, the law
        ``initial`` solves, gives the primal-dual iteration its dual variable (the yield stress, nearly
        independent of eps where the velocity is not; without it Newton crawls through the first steps
        after a drop in eps: heap 72 x 80, eps/10, 13 Newton steps instead of 10), and a tangent
        predictor moves ``initial`` to first order in eps (:func:`tangent_predictor`: 10 -> 7 steps).
        Newton, with the primal-dual Jacobian where it applies, whatever the configured strategy:
        Picard would need hundreds of sweeps, the primal Jacobian 200 steps, for this one level."""
        # the discretisation of the solve it re-solves (chosen under the configured strategy and
        # options), recorded with that choice's reason
        choice = chosen_discretization(self.params, problem)
        quiet = self.params.model_copy(update={"continuation": [], "progress": False, "strategy": "newton",
                                               "linearization": "auto", "sequencing": False,
                                               "discretization": choice[0]})
        return self._solve(problem, initial, quiet, previous, fields, reuse=True, choice=choice)

    def predict(self, problem: Problem, initial: np.ndarray, previous) -> Result:
        """The first-order prediction of the answer at ``problem``'s eps from the converged ``initial`` of
        ``previous`` (the same law at another eps): one linear solve (:func:`tangent_predictor`), no
        Newton step; on the system and linear solver of the last solve where it is the same grid. The
        regularisation-error estimate's first try on large grids (rheoflow.drivers.regularization_error),
        where a re-solve's Newton steps cost as much as the finest grid's own."""
        from .continuation import Record
        from .results import build_result

        start = time.perf_counter()
        reused = self._reused(problem)
        name, why = chosen_discretization(self.params, problem)
        system, linear = reused if reused else (discrete_system(problem, name), linear_solver(self.params.linear_solver))
        x0, _ = _start(system, problem.rheology, initial, None)
        x = tangent_predictor(system, linear, x0, previous, problem.rheology)
        rec = Record(linear_solves=1, converged=True)
        result = build_result(system, x, rec, {"solver": self.name, "strategy": "tangent prediction in eps",
                                               "discretization": name, "discretization_choice": why,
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
        kept = self._kept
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

    def _solve(self, problem, initial, p, previous=None, fields=None, reuse=False, choice=None) -> Result:
        """One solve: the exact route (:meth:`_solve_exact`) for a yield-stress law without
        regularisation, else the continuation in eps by the ``strategy``'s route
        (:mod:`rheoflow.solvers.routes`), from ``initial`` (and its extra ``fields``) if given, moved
        towards the answer where ``previous`` (the law ``initial`` solves) is given; ``choice``, the
        ``(discretization, reason)`` already chosen (a re-solve's), else chosen here."""
        from ..progress import ProgressBar
        from .results import build_result

        name, why = choice or chosen_discretization(p, problem)
        p = p.model_copy(update={"discretization": name})
        if problem.kind == "plane":
            return self._solve_plane(problem, p, why)
        start = time.perf_counter()
        reused = self._reused(problem) if reuse else None
        self._kept = None
        law = problem.rheology
        if law.exact_yield:  # a yield-stress law, solved exactly
            return self._solve_exact(problem, build_system(problem), initial, start, p, why)
        system = reused[0] if reused else discrete_system(problem, p.discretization)
        levels, scales = continuation_levels(law, problem.material.shear_rate_scale, p.continuation)
        x0, warm = _start(system, law, initial, fields)
        route = (NewtonRoute(problem, system, p, reused and reused[1]) if p.strategy == "newton"
                 else PicardRoute(problem, system, p))
        x0 = route.prepare(x0, previous if warm else None, law)
        with ProgressBar(len(levels), label=f"rheoflow {p.strategy}",
                         enabled=None if p.progress else False) as bar:
            system, x, rec, grids = route.run(levels, x0, initial is not None,
                                              _reporter(bar, problem.material.shear_rate_scale if scales else None))
        settings = route.settings(system, grids, rec)  # after the solve: an automatic choice names what it used
        self._kept = route.kept
        result = build_result(system, x, rec, {
            "solver": self.name, "strategy": p.strategy, "discretization": p.discretization,
            "discretization_choice": why, "rtol": p.rtol,
            "level_rtol": p.level_rtol,
            "convergence_criterion": "relative residual |R|_2 / |R(u=0)|_2", **settings,
            "continuation_scales": np.asarray(scales, float),
            "continuation_inserted": np.asarray([lv.regularization.eps / problem.material.shear_rate_scale
                                                 for lv in rec.inserted], float),
            "residual_floor": rec.floor,
            "message": rec.message or ("converged to the round-off floor of the residual, above rtol"
                                       if rec.floor_limited else "converged")})
        result.wall_time_s = time.perf_counter() - start
        return result

    def _solve_plane(self, problem, p, why) -> Result:
        """An in-plane problem (:mod:`rheoflow.solvers.plane_route`): the continuation in eps on the staggered
        Stokes system, from the last in-plane answer where it is the same grid (a re-solve at another eps)."""
        from ..progress import ProgressBar
        from .plane_route import PlaneRoute

        law = problem.rheology
        levels, scales = continuation_levels(law, problem.material.shear_rate_scale, p.continuation)
        path = None
        if law.exact_yield:  # the exact in-plane route
            from .plane_exact import PATH_EPS, path_law

            path, scales = continuation_levels(path_law(law, PATH_EPS * problem.rate_scale),
                                               problem.material.shear_rate_scale, p.continuation)
        kept = self._plane
        start = kept[1] if kept is not None and kept[0] == _grid_key(problem.axes) else None
        route = PlaneRoute(problem, p, self.name)
        with ProgressBar(len(levels), label=f"rheoflow in-plane {p.strategy}",
                         enabled=None if p.progress else False) as bar:
            result, x = route.run(levels, scales, _reporter(bar, problem.material.shear_rate_scale if scales else None),
                                  start, path)
        self._plane = (_grid_key(problem.axes), x) if result.converged else None
        result.attrs["discretization_choice"] = why
        return result

    def _solve_exact(self, problem, system, initial, start, p, why):
        """``regularization.kind: none``: path following and multiplier updates (:mod:`rheoflow.solvers.exact`)
        on the discretisation ``p`` names (``why``: the choice, recorded)."""
        from ..progress import ProgressBar
        from .exact import check_exact, exact_cell_fields, solve_exact
        from .results import field_units, from_fipy_order

        check_exact(problem)
        disc = system.momentum
        law = problem.rheology
        x0, _ = _start(system, law, initial, None)
        linear = linear_solver(p.linear_solver)
        with ProgressBar(1, label="rheoflow exact", enabled=None if p.progress else False) as bar:
            u, lam, strain, rec = solve_exact(system, law, x0, p.rtol, p.level_rtol, p.max_iterations or 200,
                                              linear, p.line_search, progress=_reporter(bar),
                                              discretization=p.discretization)
        fields = exact_cell_fields(problem, disc, u, lam, strain, p.discretization)
        message = rec.message or "converged"
        attrs = {"solver": self.name, "strategy": "exact", "discretization": p.discretization,
                 "discretization_choice": why, "rtol": p.rtol, "level_rtol": p.level_rtol,
                 "convergence_criterion": "relative residual |R|_2 / |R(u=0)|_2 and compatibility defect "
                                          "|A r (g - d)|_2 / |R(u=0)|_2",
                 "exact_method": rec.method, "linear_solver": linear.describe(), "linear_solves": rec.linear_solves,
                 "path_eps_per_s": rec.path_eps, "path_regularization_error": rec.path_error,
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


def _grid_key(axes):
    return tuple((a.name, a.faces.tobytes()) for a in axes)


def _reporter(bar, rate=None):
    """Progress of a continuation: level k of n (n grows where the step control puts levels in; the bar
    never goes back), and within it the residual's way down, on a log scale; the level's eps in units
    of ``rate`` = sqrt(g/d) where given."""
    shown = [0.0]

    def report(k, n, r, tol, rec, law):
        done = min(1.0, max(0.0, math.log10(max(r, 1e-300)) / math.log10(tol))) if tol < 1 else 1.0
        shown[0] = max(shown[0], bar.total * (k + done) / n)
        eps = f"eps {law.regularization.eps / rate:.0e} sqrt(g/d), " if rate else ""
        bar.update(shown[0], f"level {k + 1}/{n} ({eps}iteration {rec.iterations}, residual {r:.1e})")
    return report
