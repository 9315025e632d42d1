"""Answers that need no mesh solve: a scene's declared exact path (e.g. homogeneous plane shear).

The geometry's ``analytic(rheology, cells, solver)`` (:meth:`Geometry.analytic`) returns an :class:`AnalyticAnswer` (or None where it has no
exact answer for that law: then one solve answers it); the driver records it
as such: root attributes ``solver = "analytic"``, ``linear_solves = 0``, ``iterations = 0``, and the
method in ``method``. The cell fields go through the same builder as every solver's.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .base import Driver, finish


@dataclass
class AnalyticAnswer:
    """An exact state: the problem it answers (axes, law, pressure), its cell velocity, shear rate and
    shear stress (known exactly, not recomputed from a regularised law), and how it was obtained."""

    problem: object
    u: np.ndarray
    shear_rate: np.ndarray
    shear_stress: np.ndarray
    method: str
    notes: dict = field(default_factory=dict)
    diagnostics: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)  # a law's own fields (e.g. a zero fluidity), cell values


class Analytic(Driver):
    """The scene's exact answer, with no mesh and no iteration; one solve where the scene has none for
    this law (``geometry.analytic`` returns None)."""

    def run(self, geometry, solver, rheology, cells):
        from ..result import Result
        from ..solvers.results import cell_fields, field_units
        from .base import SingleSolve

        start = time.perf_counter()
        answer = geometry.analytic(rheology, cells, solver)
        if answer is None:
            return SingleSolve().run(geometry, solver, rheology, cells)
        problem = answer.problem
        P = np.asarray(problem.pressure(problem.cell_coords()), float) * np.ones(problem.shape)
        # the stress is exact: the fields use it, not the regularised eta(|gd|) |gd|
        fields = cell_fields(problem, answer.u, answer.shear_rate, P, extra=answer.extra or None,
                             shear_stress=answer.shear_stress)
        result = Result(mesh={a.name: a.centres for a in problem.axes}, fields=fields, converged=True,
                        iterations=0, residual_history=np.array([]), units=field_units(problem),
                        attrs={"solver": "analytic", "configured_solver": solver.name, "method": answer.method,
                               "discretization": "none (closed form, no mesh)",
                               "linear_solves": 0, "regularization": "none (exact)",
                               "regularization_kind": "none", "message": "exact answer, no mesh solve",
                               **answer.notes})
        result = finish(geometry, problem, result, extra=answer.diagnostics, solver=solver, estimate=False)
        result.wall_time_s = time.perf_counter() - start
        return result
