"""Plain Picard (fixed-point viscosity) iteration on FiPy terms: the baseline Newton is measured against.

Each sweep freezes the face viscosity at the current velocity and solves the linear problem

    DiffusionTerm(coeff = eta_f) + f = 0

with FiPy's LU solver, the walls imposed by ``CellVariable.constrain``. The fixed point is the same
discrete problem as Newton's (FiPy's two-point flux equals the normal face gradient of
:mod:`rheoflow.solvers.operators`). It converges linearly, with a rate set by d ln(eta)/d ln|gd|.
It follows the same continuation schedule and the same relative-residual criterion as Newton.
"""
from __future__ import annotations

import numpy as np

from . import _fipy
from .newton import Record, reference_norm, stalled_at_floor

LINEAR_SOLVER = "fipy LinearLUSolver (scipy suite)"


def picard(disc, levels, u, rtol, level_rtol, max_iterations) -> tuple[np.ndarray, Record]:
    fp = _fipy.fipy()
    mesh = disc.mesh
    var = fp.CellVariable(mesh=mesh, value=u)
    if disc.dirichlet.any():
        var.constrain(fp.FaceVariable(mesh=mesh, value=disc.wall_value), where=fp.FaceVariable(mesh=mesh, value=disc.dirichlet))
    coeff = fp.FaceVariable(mesh=mesh, value=1.0)
    source = fp.CellVariable(mesh=mesh, value=disc.force / disc.volumes)
    equation = fp.DiffusionTerm(coeff=coeff) + source
    lu = fp.LinearLUSolver(tolerance=1e-15, iterations=10)
    rec = Record()
    ref = reference_norm(disc, levels[0])
    for k, law in enumerate(levels):
        tol = rtol if k == len(levels) - 1 else max(rtol, level_rtol)
        r = np.linalg.norm(disc.residual(u, law)) / ref
        while r > tol:
            if rec.iterations >= max_iterations:
                rec.message = f"no convergence in {max_iterations} Picard sweeps (residual {r:.2e})"
                return u, rec
            coeff.setValue(disc.face_viscosity(u, law))
            equation.solve(var, solver=lu)
            u = np.array(var.value)
            r, r_before = np.linalg.norm(disc.residual(u, law)) / ref, r
            rec.iterations += 1
            rec.linear_solves += 1
            rec.history.append(r)
            if r > tol and stalled_at_floor(rec, disc, u, law, ref, r, r_before, reduction=1.0):
                break
    rec.converged = True
    rec.floor = disc.residual_floor(u, levels[-1]) / ref
    return u, rec
