"""FiPy finite-volume transient solver (``solver.backend: fipy_transient``).

Marches ``rho du/dt = div(eta(|grad u|, P) grad u) + f`` from rest (or from ``initial``) on any 1-D or
2-D :class:`~rheoflow.geometry.base.Problem`: the same mesh, boundaries, pressure and exact sparse
Jacobian as the steady backend (:mod:`rheoflow.solvers.operators`), with implicit backward Euler or
variable-step BDF2 in time, Newton on each step and adaptive steps from a local error estimate
(:mod:`rheoflow.solvers.timestepping`). The regularised law is used at its target scale throughout
(the time step, not an eps continuation, keeps each Newton solve close to its start).

Stops at ``t_end``, or earlier at steady state: when the relative steady residual
``|R(u)|_2 / |R(0)|_2`` (the steady backend's convergence criterion, i.e. the acceleration relative to
the driving force) falls below ``steady_rtol``. Every accepted step is recorded in ``Result.time``
(``t``, ``dt``, ``surface_velocity``, ``flow_rate``, ``steady_residual``, ``newton_iterations``);
``Result.snapshots`` holds ``u`` and ``shear_rate`` (and ``ill_posed`` for mu(I)-type laws) at the
requested ``output_times``. In 2-D, cells in the ill-posed region of the law (Barker et al., J. Fluid
Mech. 779, 794 (2015)) are reported and warned about: such transient results need a grid check.
"""
from __future__ import annotations

import math
import time
import warnings
from typing import Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from ..geometry.base import Problem
from ..result import Result
from ..schema import StrictModel
from .base import Cells, CellsField, Solver, cell_fields
from .fipy_steady import _from_fipy_order, _to_fipy_order


class IllPosedWarning(UserWarning):
    """A transient 2-D run entered the ill-posed region of its law."""


class FipyTransientParams(StrictModel):
    scheme: Literal["bdf2", "backward_euler"] = Field("bdf2", description="implicit time integrator")
    cells: Cells = CellsField
    t_end: float = Field(10.0, gt=0, description="final time [s] (the run may stop earlier at steady state)")
    output_times: list[float] = Field(default_factory=list, description="times [s] of field snapshots, in [0, t_end]")
    stop_at_steady: bool = Field(True, description="stop once the steady residual is below steady_rtol")
    steady_rtol: float = Field(1e-8, gt=0, lt=1, description="relative steady residual |R(u)|/|R(0)| of steady state")
    adaptive: bool = Field(True, description="adapt the step to the local error; else fixed steps of dt_initial")
    time_rtol: float = Field(1e-4, gt=0, lt=1, description="relative local error per step")
    time_atol: float = Field(1e-9, gt=0, description="absolute local error per step [m/s]")
    dt_initial: float | None = Field(None, gt=0, description="first step [s]; default 1e-6 t_end")
    dt_max: float | None = Field(None, gt=0, description="largest step [s]; default t_end / 10")
    newton_rtol: float = Field(1e-10, gt=0, lt=1, description="relative residual of each step's Newton solve")
    newton_max_iterations: int = Field(30, gt=0, description="Newton iterations per step before it is retried smaller")
    max_steps: int = Field(100_000, gt=0, description="accepted steps allowed")
    progress: bool = Field(True, description="progress bar on stderr (only when it is a terminal)")

    @field_validator("output_times")
    @classmethod
    def _times_inside(cls, v, info: ValidationInfo):
        t_end = info.data.get("t_end", math.inf)  # absent when t_end itself is invalid (reported on its own)
        outside = [t for t in v if not 0 <= t <= t_end]
        if outside:
            bound = f"t_end = {t_end:g}" if math.isfinite(t_end) else "t_end"
            raise ValueError(f"{outside} lie outside [0, {bound}] s")
        return v


class FipyTransient(Solver):
    """FiPy finite-volume transient solver: BDF2 or backward Euler, Newton per step, adaptive steps."""

    Params = FipyTransientParams
    transient = True  # scenes with a cheaper steady reduction (simple shear) hand it their mesh problem

    def solve(self, problem: Problem, initial: np.ndarray | None = None) -> Result:
        from ..progress import ProgressBar
        from . import timestepping as ts
        from .newton import LINEAR_SOLVER, newton
        from .operators import Discretization

        p = self.params
        start = time.perf_counter()
        disc = Discretization.build(problem)
        law, shape = problem.rheology, problem.shape
        mass = problem.material.rho * disc.volumes
        order = ts.ORDER[p.scheme]
        u = np.zeros(len(disc.volumes)) if initial is None else _to_fipy_order(np.asarray(initial, float))
        ref = max(np.linalg.norm(disc.residual(np.zeros_like(u), law)), 1e-300)
        top = _top_cells(shape)

        times, states, steps = [0.0], [u], []  # the last accepted states (newest last), their steps
        series = {k: [] for k in ("t", "dt", "surface_velocity", "flow_rate", "steady_residual",
                                  "newton_iterations")}
        snaps = {"t": [], "u": [], "shear_rate": [], "ill_posed": []}
        pending = sorted(set(p.output_times))
        stats = {"rejected_error": 0, "rejected_newton": 0, "linear_solves": 0}
        ill_posed_max = 0.0

        def record(t, u, dt, r, its):
            for key, value in (("t", t), ("dt", dt), ("surface_velocity", float(np.max(u[top]))),
                               ("flow_rate", float(np.sum(u * disc.volumes))), ("steady_residual", r),
                               ("newton_iterations", its)):
                series[key].append(value)

        def snapshot(t, u):
            nonlocal ill_posed_max
            f = cell_fields(problem, u, disc.cell_shear_rate(u), disc.cell_pressure)
            snaps["t"].append(t)
            snaps["u"].append(_from_fipy_order(u, shape))
            snaps["shear_rate"].append(_from_fipy_order(f["shear_rate"], shape))
            if "ill_posed" in f:
                snaps["ill_posed"].append(_from_fipy_order(f["ill_posed"], shape))
                if problem.dimension == 2:
                    ill_posed_max = max(ill_posed_max, float(np.mean(f["ill_posed"])))

        t, dt = 0.0, p.dt_initial or 1e-6 * p.t_end
        dt_max = p.dt_max or p.t_end / 10
        r_steady = np.linalg.norm(disc.residual(u, law)) / ref
        record(0.0, u, 0.0, r_steady, 0)
        while pending and pending[0] <= 0.0:
            snapshot(pending.pop(0), u)
        steady = p.stop_at_steady and r_steady <= p.steady_rtol
        message = "steady state at t = 0" if steady else ""
        with ProgressBar(p.t_end, label="rheoflow t", enabled=None if p.progress else False) as bar:
            while not steady and t < p.t_end * (1 - 1e-12):
                if len(steps) >= p.max_steps:
                    message = f"stopped after max_steps = {p.max_steps} steps at t = {t:.6g} s"
                    break
                if dt < 1e-14 * max(t, p.t_end):
                    message = f"time step underflow at t = {t:.6g} s (dt = {dt:.3g} s)"
                    break
                target = min([p.t_end] + pending)
                h = min(dt, dt_max, target - t)
                if target - t - h < 1e-9 * h:
                    h = target - t
                landing = h < min(dt, dt_max)
                # backward Euler until BDF2 (and its error estimate, the predictor) has its history
                k = max(1, min(order, len(states) - 1)) if p.adaptive else min(order, len(states))
                a0, a1, a2 = ts.coefficients(k, h, steps[-1] if steps else None)
                history = a1 * states[-1] + (a2 * states[-2] if k == 2 else 0.0)
                estimate = p.adaptive and len(states) > k
                guess = ts.predict(times[-(k + 1):], states[-(k + 1):], t + h) if estimate else states[-1]
                step_op = ts.StepOperator(disc, mass, a0, history, h)
                u_new, rec = newton(step_op, [law], guess, p.newton_rtol, p.newton_rtol,
                                    p.newton_max_iterations, line_search=True)
                stats["linear_solves"] += rec.linear_solves
                if not rec.converged or not np.all(np.isfinite(u_new)):
                    stats["rejected_newton"] += 1
                    dt = 0.25 * h
                    continue
                if estimate:
                    lte = ts.milne_factor(k, h, steps[::-1]) * (u_new - guess)
                    err = ts.error_norm(lte, u_new, p.time_rtol, p.time_atol)
                    if err > 1.0:
                        stats["rejected_error"] += 1
                        dt = ts.next_step(h, err, k)
                        continue
                    proposal = ts.next_step(h, err, k)
                    dt = max(proposal, dt) if landing else proposal  # a step clipped to land keeps the proposal
                elif not p.adaptive:
                    dt = p.dt_initial or 1e-6 * p.t_end
                t += h
                times, states, steps = (times + [t])[-3:], (states + [u_new])[-3:], steps + [h]
                r_steady = np.linalg.norm(disc.residual(u_new, law)) / ref
                record(t, u_new, h, r_steady, rec.iterations)
                while pending and pending[0] <= t * (1 + 1e-12):
                    snapshot(pending.pop(0), u_new)
                steady = p.stop_at_steady and r_steady <= p.steady_rtol
                bar.update(t, note=f"dt {h:.2e} s, steady residual {r_steady:.1e}")
        u = states[-1]
        if steady and not message:
            message = f"steady state (relative residual {r_steady:.2e} <= {p.steady_rtol:g}) at t = {t:.6g} s"
        elif not message:
            message = f"reached t_end = {p.t_end:g} s (steady residual {r_steady:.2e})"
        finished = steady or t >= p.t_end * (1 - 1e-12)

        fields = cell_fields(problem, u, disc.cell_shear_rate(u), disc.cell_pressure)
        if problem.dimension == 2 and "ill_posed" in fields:
            ill_posed_max = max(ill_posed_max, float(np.mean(fields["ill_posed"])))
        notes = []
        if ill_posed_max > 0:
            note = (f"{law.name}: up to {100 * ill_posed_max:.1f}% of the cells were in the ill-posed region of "
                    "the law (Barker et al. 2015); 2-D transient results there may not converge under grid "
                    "refinement (see /fields/ill_posed, /snapshots/ill_posed)")
            warnings.warn(note, IllPosedWarning, stacklevel=2)
            notes.append(note)
        n_steps = len(series["t"]) - 1
        accepted = np.asarray(series["dt"][1:], float)
        result = Result(
            mesh={a.name: a.centres for a in problem.axes},
            fields={k: _from_fipy_order(v, shape) for k, v in fields.items()},
            converged=bool(finished), iterations=n_steps, residual_history=np.asarray(series["steady_residual"]),
            attrs={"solver": self.name, "transient": True, "scheme": p.scheme, "adaptive": p.adaptive,
                   "time_rtol": p.time_rtol, "time_atol": p.time_atol, "steady_rtol": p.steady_rtol,
                   "newton_rtol": p.newton_rtol, "steps": n_steps,
                   "rejected_steps_error": stats["rejected_error"], "rejected_steps_newton": stats["rejected_newton"],
                   "dt_min": float(accepted.min()) if n_steps else math.nan,
                   "dt_max": float(accepted.max()) if n_steps else math.nan,
                   "t_final": t, "steady_state_reached": bool(steady),
                   "convergence_criterion": "steady: relative residual |R|_2 / |R(u=0)|_2; residual_history "
                                            "holds it after every accepted step",
                   "linear_solver": LINEAR_SOLVER, "linear_solves": stats["linear_solves"],
                   "regularization": law.regularization.describe(),
                   "regularization_kind": law.regularization.kind,
                   "regularization_eps_per_s": law.regularization.eps,
                   "ill_posed_fraction_max": ill_posed_max, "message": message},
        )
        result.time = {k: np.asarray(v, float) for k, v in series.items()}
        result.units["flow_rate"] = "m^2/s" if problem.dimension == 1 else "m^3/s"  # integral of u over the domain
        result.snapshots = {k: np.asarray(v) for k, v in snaps.items() if len(v)}
        if notes:
            result.attrs["transient_notes"] = "; ".join(notes)
        result.wall_time_s = time.perf_counter() - start
        return result


def _top_cells(shape):
    """FiPy indices of the cells along the ``<last axis>_max`` side (free surface or top plate)."""
    index = np.arange(int(np.prod(shape)))
    return index if len(shape) == 0 else _from_fipy_order(index, shape)[..., -1].ravel()
