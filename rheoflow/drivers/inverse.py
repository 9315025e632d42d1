"""Inverse mode: the slope that carries an imposed flow rate (Jop, Forterre & Pouliquen 2006).

Experiments impose the flow rate ``Q`` and measure the slope. ``Q`` grows monotonically with
``tan(theta)`` between the yield slope (a static heap carries nothing but regularisation creep) and
the law's limiting friction. A regularised law first solves at the yield slope: its creep flow rate is
a floor no slope goes below, and a smaller target is refused there, in one solve (exit 2, naming the
floor). The slope is then bracketed from below, then found by the Illinois
variant of regula falsi on ``Q(tan theta)/Q_target - 1`` (Dowell & Jarratt, BIT 11, 168 (1971)), each
solve warm-started from the previous one. The depth is held fixed during the root find (chosen
automatically at the first slope that carries the flow), so that ``Q(theta)`` is a smooth function of
the slope alone. ``Q`` is the geometry's own ``flow_rate`` observable.

A geometry driven this way is driven by :mod:`rheoflow.drivers.depth` too: a
:class:`~rheoflow.geometry.base.SlopedLayer`, whose ``static_slope(rheology)`` (tan theta below which it
is static) is where the search starts.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, NoSteadyFlowError
from ..schema import G
from .base import Driver, Tally, finish
from .depth import solve_at, solve_auto_depth

BRACKET_STEPS = (0.1, 0.25, 0.45, 0.65, 0.8, 0.9, 0.96, 0.99)  # fractions of the way to the friction limit
MAX_ROOT_ITERATIONS = 40


class InverseSlope(Driver):
    """Find ``tan(theta)`` with ``flow_rate = target`` [m^2/s] to ``rtol``; ``key``/``shown`` name the
    configured control in messages (``flow_rate`` or ``Q_star`` and its value)."""

    def __init__(self, target: float, rtol: float, key: str, shown: float):
        self.target, self.rtol, self.key, self.shown = target, rtol, key, shown

    def run(self, geometry, solver, rheology, cells):
        m = geometry.material
        scale = m.d**1.5 * G**0.5
        target = self.target
        limit = rheology.friction_limit()
        s_static = geometry.static_slope(rheology)
        s_top = limit if math.isfinite(limit) else max(4 * s_static, 1.0) * 50
        tally = Tally()
        history = []  # (tan theta, Q)

        def evaluate(s, fixed_depth, initial, initial_problem):
            theta = math.degrees(math.atan(s))
            if fixed_depth is None:
                prob, res = solve_auto_depth(geometry, solver, rheology, cells, theta, tally, initial,
                                             initial_problem)
            else:
                prob, res = solve_at(geometry, solver, rheology, cells, theta, fixed_depth, tally, initial,
                                     initial_problem)
            if not res.converged:
                return prob, res, None
            q = prob.observe({"u": res.u})["flow_rate"]
            history.append((s, q))
            return prob, res, q

        lo, f_lo = s_static, -1.0  # a static heap carries no flow (up to creep)
        prob = res = None
        if rheology.needs_regularization and rheology.regularization.kind != "none":
            # a regularised static heap creeps: the flow rate at the yield slope is a floor that no slope
            # goes below, so a smaller target is refused after this one solve (not after a failed root find)
            prob, res, q_floor = evaluate(s_static, geometry.fixed_depth, None, None)
            if q_floor is not None and q_floor >= target:
                raise ConfigError(
                    f"geometry.{self.key}={self.shown:g}: below the creep floor of the regularisation: at the "
                    f"yield slope theta = {math.degrees(math.atan(s_static)):.4g} deg the heap, static but "
                    f"regularised ({rheology.regularization.describe()}), already carries Q = {q_floor:.4g} m^2/s "
                    f"(Q* = {q_floor / scale:.4g}) by creep alone; lower rheology.regularization.scale or ask "
                    "for a larger flow rate")
            if q_floor is not None:
                lo, f_lo = s_static, q_floor / target - 1
        for fraction in BRACKET_STEPS:
            s = s_static + fraction * (s_top - s_static)
            prob, res, q = evaluate(s, geometry.fixed_depth, res.u if res is not None else None, prob)
            if q is None:
                break
            if q >= target:
                hi, f_hi = s, q / target - 1
                break
            lo, f_lo = s, q / target - 1
        else:
            q = None
        if q is None or q < target:
            best = max((h[1] for h in history), default=0.0)
            at = max(history, key=lambda h: h[1])[0] if history else s_static
            raise NoSteadyFlowError(
                f"geometry.{self.key}={self.shown:g}: no slope below the limiting friction arctan({limit:.5g}) "
                f"carries this flow rate; the largest steady flow rate found is {best:.4g} m^2/s "
                f"(Q* = {best / scale:.4g}) at theta = {math.degrees(math.atan(at)):.3f} deg")
        depth = prob.axes[-1].faces[-1]
        best = (prob, res, hi, f_hi)
        for _ in range(MAX_ROOT_ITERATIONS):
            if abs(best[3]) <= self.rtol:
                break
            s = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            prob, res, q = evaluate(s, depth, best[1].u, best[0])
            if q is None:
                break
            f = q / target - 1
            if abs(f) < abs(best[3]):
                best = (prob, res, s, f)
            if f * f_hi < 0:
                lo, f_lo = hi, f_hi
            else:
                f_lo *= 0.5  # Illinois: halve the retained end's value so that it is not kept forever
            hi, f_hi = s, f
        prob, res, s, f = best
        res.attrs["theta_search"] = "Illinois regula falsi on Q(tan theta), depth held fixed"
        extra = {"theta_found_deg": math.degrees(math.atan(s)), "inverse_iterations": len(history),
                 "target_flow_rate": target, "flow_rate_relative_error": f,
                 "inverse_converged": bool(abs(f) <= self.rtol)}
        if not extra["inverse_converged"]:
            res.converged = False
            res.attrs["message"] = (f"inverse mode: flow rate matched to {abs(f):.2e} only, "
                                    f"not {self.rtol:g}, after {len(history)} solves")
        out = finish(geometry, prob, res, tally, extra, solver=solver)
        tried = np.array(history)
        out.profiles["inverse_tan_theta"] = tried[:, 0]
        out.profiles["inverse_flow_rate"] = tried[:, 1]
        out.units.update({"/diagnostics/inverse_tan_theta": "1", "/diagnostics/inverse_flow_rate": "m^2/s",
                          "/diagnostics/target_flow_rate": "m^2/s", "/diagnostics/theta_found_deg": "deg"})
        return out
