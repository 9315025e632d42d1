"""Which ``solver`` options each route of the FiPy steady solver uses, and the combinations it refuses.

Three routes answer a steady run (docs/numerics.md, "Routes and options"):

- ``newton``: the regularised (or yield-stress-free) problem by Newton, with continuation in eps, grid
  sequencing, nonlinear elimination, the primal or primal-dual Jacobian and any registered linear solver;
- ``picard``: the same problem by fixed-point viscosity on FiPy's DiffusionTerm, solved by FiPy's own
  ``LinearLUSolver`` (no Jacobian, no line search, no grid sequence);
- ``exact``: a yield-stress law with ``rheology.regularization.kind: none``, by the method of multipliers
  (:mod:`rheoflow.solvers.exact`), which follows its own penalties (no continuation in eps, no grid
  sequence, no elimination, its own linearisation) and has no regularisation error to estimate.

A key given in the config (pydantic's ``model_fields_set``) with a value other than its default that its
route does not use is refused at validation with one line naming it and the key that chose the route
(exit 2), so that no accepted option is silently dropped; a key left at (or set back to) its default is
not "given". ``sequencing: false``, ``elimination: false`` and ``regularization_error: false`` say what
every route without them does, and are accepted everywhere.
"""
from __future__ import annotations

import math

import numpy as np

from ..config import show_value
from ..errors import ConfigError
from ..rheology.base import YieldStressLaw
from .linear import Banded

EVERY_ROUTE = frozenset({"strategy", "cells", "rtol", "max_iterations", "progress", "threads", "discretization"})
USES = {
    "newton": None,  # every key
    "picard": EVERY_ROUTE | {"level_rtol", "continuation", "regularization_error", "regularization_error_method"},
    "exact": EVERY_ROUTE | {"level_rtol", "line_search", "linear_solver"},
    "plane": EVERY_ROUTE | {"level_rtol", "continuation", "line_search", "linear_solver", "regularization_error",
                            "regularization_error_method", "linearization"},
}
WHY = {
    "picard": "solver.strategy: picard, which iterates on FiPy's DiffusionTerm and solves with FiPy's "
              "LinearLUSolver (no Jacobian, line search, grid sequence or elimination)",
    "plane": "an in-plane scene, whose staggered Stokes system has no grid sequence or elimination",
    "exact": "rheology.regularization.kind: none, whose exact solve follows its own penalties (no continuation "
             "in eps, grid sequence or elimination, its own linearisation, no regularisation error)",
}
OFF = {"sequencing": False, "elimination": False, "regularization_error": False}
"""Values that ask for nothing a route lacks."""


def route(params, yield_stress: bool, kind: str) -> str:
    """``exact``, ``picard`` or ``newton``: which route answers ``params`` for a law with
    (``yield_stress``) or without a yield stress regularised by ``kind``."""
    if yield_stress and kind == "none":
        return "exact"
    return params.strategy


def check(params, yield_stress: bool, kind: str, dims: int, scene: str, in_plane: bool = False) -> None:
    """Raise a one-line :class:`~rheoflow.errors.ConfigError` for the first option of ``params`` (the
    ``solver`` section) that cannot work with the rest of the run: a law with (``yield_stress``) or
    without a yield stress, regularised by ``kind``, on the ``dims``-D scene ``scene`` (``in_plane``: a
    velocity vector and a pressure)."""
    if in_plane:
        _check_plane(params, yield_stress, kind, scene)
    which = "plane" if in_plane else route(params, yield_stress, kind)
    if which == "exact" and params.strategy == "picard":
        raise ConfigError("solver.strategy: picard has no exact yield-stress solve (rheology.regularization.kind: "
                          "none); use strategy: newton, or a regularisation kind")
    uses = USES[which]
    if uses is not None:
        fields = type(params).model_fields
        for key in sorted(params.model_fields_set - uses):
            value = getattr(params, key)
            if value == fields[key].default or OFF.get(key, object()) is value:
                continue
            raise ConfigError(f"solver.{key}: {show_value(value)} is not used with {WHY[which]}; remove it "
                              f"(--set solver.{key}={_default(fields[key].default)})")
    if params.discretization == "p1_dual":
        _check_p1(params, which, dims, scene)
    if params.linearization == "primal_dual" and not yield_stress:
        raise ConfigError("solver.linearization: primal_dual needs a yield-stress law (the yield stress is its "
                          "dual face variable); this law has none: use auto or primal")
    if params.linear_solver == "banded" and dims != 1:
        raise ConfigError(f"solver.linear_solver: banded takes bands of at most {Banded.MAX_BANDWIDTH} unknowns (1-D "
                          f"grids); geometry.kind: {scene} is {dims}-D here: use auto or superlu")


def _check_plane(params, yield_stress, kind, scene) -> None:
    """What the in-plane route cannot do yet: the exact yield-stress solve by Picard, the P1 discretisation
    (a law's fields: :func:`rheoflow.solvers.plane_fluidity.check_plane_fields`, on the scene's problem)."""
    if yield_stress and kind == "none" and params.strategy == "picard":
        raise ConfigError("solver.strategy: picard has no exact yield-stress solve (rheology.regularization.kind: "
                          "none); use strategy: newton, or a regularisation kind")
    if params.discretization == "p1_dual":
        raise ConfigError(f"solver.discretization: {params.discretization} has no in-plane form; geometry.kind: "
                          f"{scene} is solved on the staggered finite-volume grid (fv)")


def _default(value) -> str:
    """A default as ``--set`` writes it."""
    return "null" if value is None else str(value).lower() if isinstance(value, bool) else str(value)


P1_LACKS = {"elimination": True}
"""Options of the FV Newton that the P1 problem has not (yet): nonlinear elimination is built on the FV
faces."""

P1_UP_TO = 40000
"""Cells up to which ``solver.discretization: auto`` takes ``p1_dual`` where it applies; above, ``fv``,
whose grid sequence with nonlinear elimination costs less: heap 288 x 320 (46,080 cells solved) P1
sequenced 4.8 s against FV's 3.3 s, 576 x 640 24.5 s against 12.7 s (docs/discretization.md, "The
default")."""


def chosen_discretization(params, problem) -> tuple[str, str]:
    """``(name, why)``: the discretisation ``solver.discretization`` names, ``auto`` resolved for
    ``problem``: ``p1_dual`` for a yield-stress law on a uniform 2-D single-field Newton grid of walls
    and free sides up to :data:`P1_UP_TO` cells (where the yield surface crossing the cells holds FV to first
    order: on the heap P1 is 11 times closer to the grid limit, docs/discretization.md), else ``fv``
    (second order for a law without yield stress, where P1 drops the free-surface strip and is first
    order), with the reason; recorded in the result (``discretization``, ``discretization_choice``)."""
    if params.discretization != "auto":
        return params.discretization, "given (solver.discretization)"
    from .dual_mesh import unsupported

    cells = math.prod(problem.shape)
    lacking = [key for key, value in P1_LACKS.items() if getattr(params, key) == value]
    if problem.kind == "plane":
        why = "an in-plane scene: the staggered FV grid"
    elif problem.dimension != 2:
        why = "a 1-D grid, where P1 is the FV two-point scheme"
    elif params.strategy == "picard":
        why = "solver.strategy: picard iterates on FiPy's FV DiffusionTerm"
    elif problem.equations:
        why = f"{problem.rheology.name} adds fields of its own, which P1 does not discretise"
    elif not isinstance(problem.rheology, YieldStressLaw):
        why = f"{problem.rheology.name} has no yield stress: FV is second order there, P1 first"
    elif any(not np.allclose(np.diff(a.faces), np.diff(a.faces)[0], rtol=1e-9, atol=0) for a in problem.axes):
        why = ("a graded grid, where P1 is the less accurate and loses steady flows near the friction "
               "limit (docs/numerics.md, 'Routes and options')")
    elif p1_cannot := unsupported(problem):
        why = f"P1 {p1_cannot}"
    elif lacking:
        why = f"solver.{lacking[0]}: true is FV-only"
    elif cells > P1_UP_TO:
        why = f"{cells} cells, above {P1_UP_TO}, where FV's grid sequence and elimination cost less"
    else:
        return "p1_dual", (f"auto: p1_dual (a yield-stress law on a 2-D single-field grid of {cells} cells, "
                           f"at most {P1_UP_TO})")
    return "fv", f"auto: fv ({why})"


def _check_p1(params, which, dims, scene) -> None:
    """``solver.discretization: p1_dual``: a 2-D grid, the Newton or the exact route, none of the FV-only
    options of :data:`P1_LACKS` (on the exact route the route's own check has refused them already)."""
    if dims != 2:
        raise ConfigError(f"solver.discretization: p1_dual triangulates 2-D grids; geometry.kind: {scene} "
                          f"is {dims}-D here: use fv")
    if which == "picard":
        raise ConfigError("solver.discretization: p1_dual has no solver.strategy: picard (FiPy's DiffusionTerm "
                          "is the FV one); use strategy: newton or discretization: fv")
    for key, value in P1_LACKS.items():
        if getattr(params, key) == value:
            raise ConfigError(f"solver.{key}: {_default(value)} is built on the FV faces and not for "
                              f"solver.discretization: p1_dual; remove it or use discretization: fv")
