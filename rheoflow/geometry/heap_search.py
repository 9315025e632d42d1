"""The heap's outer loops: the automatic domain depth and the inverse mode (slope from flow rate).

Automatic depth. The base of the domain is not physical: the answer must not depend on it, which it
does not once a static zone separates the flowing layer from the base. Starting from
``INITIAL_DEPTH_OVER_W * W``, each solve is checked with the stress criterion (``yielded`` cells,
``|tau| > tau_y(P)``): if any cell in the bottom ``STATIC_MARGIN`` of the domain yields, the domain is
deepened to twice the deepest yielded depth (at least ``DEEPEN`` times) and solved again, warm-started
from the previous answer mapped in depth below the free surface. A law without a yield stress never
forms a static zone: it needs an explicit ``depth``.

Inverse mode. Experiments impose the flow rate ``Q`` and measure the slope (Jop et al. 2006). ``Q``
grows monotonically with ``tan(theta)`` between the yield slope (a static heap carries nothing but
regularisation creep) and the law's limiting friction. The slope is first bracketed from below, then
found by the Illinois variant of regula falsi on ``Q(tan theta)/Q_target - 1`` (Dowell & Jarratt,
BIT 11, 168 (1971)), each solve warm-started from the previous one. The depth is held fixed during the
root find (chosen automatically at the first slope that carries the flow), so that ``Q(theta)`` is a
smooth function of the slope alone.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, NoSteadyFlowError
from ..schema import G

INITIAL_DEPTH_OVER_W = 1.0
STATIC_MARGIN = 0.25  # the bottom quarter of the domain must be static
DEEPEN = 1.5
MAX_DEEPENINGS = 6
BRACKET_STEPS = (0.1, 0.25, 0.45, 0.65, 0.8, 0.9, 0.96, 0.99)  # fractions of the way to the friction limit
MAX_ROOT_ITERATIONS = 40


def initial_depth(width: float) -> float:
    return INITIAL_DEPTH_OVER_W * width


def deepest_yielded_depth(problem, result) -> float:
    """Depth below the free surface [m] of the deepest yielded cell centre (0 if none yields)."""
    z = problem.axes[1].centres
    depth = problem.axes[1].faces[-1]
    yielded_rows = np.flatnonzero(result.fields["yielded"].any(axis=0))
    return float(depth - z[yielded_rows[0]]) if len(yielded_rows) else 0.0


def remap_in_depth(u, old_problem, new_problem):
    """``u(y, H_old - z)`` on the new grid (same y), zero below the old domain: a warm start."""
    zeta_old = old_problem.axes[1].faces[-1] - old_problem.axes[1].centres
    zeta_new = new_problem.axes[1].faces[-1] - new_problem.axes[1].centres
    order = np.argsort(zeta_old)
    return np.array([np.interp(zeta_new, zeta_old[order], column[order], right=0.0) for column in u])


class Tally:
    """Every solve an outer loop made, for the record."""

    def __init__(self):
        self.solves = 0
        self.iterations = 0
        self.linear_solves = 0

    def add(self, result):
        self.solves += 1
        self.iterations += result.iterations
        self.linear_solves += int(result.attrs.get("linear_solves", result.iterations))


def solve_at(heap, solver, rheology, cells, theta_deg, depth, tally, initial=None, initial_problem=None):
    """One solve at a fixed slope and depth; ``initial`` may live on ``initial_problem``'s grid."""
    problem = heap.problem_at(rheology, cells, theta_deg, depth)
    if initial is not None and initial_problem is not None and initial_problem.shape == problem.shape:
        initial = remap_in_depth(initial, initial_problem, problem)
    result = solver.solve(problem, initial=initial)
    tally.add(result)
    return problem, result


def solve_auto_depth(heap, solver, rheology, cells, theta_deg, tally, initial=None, initial_problem=None):
    """Solve at ``theta_deg``, deepening the domain until a static zone separates flow and base."""
    p = heap.params
    if p.depth is not None:
        return solve_at(heap, solver, rheology, cells, theta_deg, p.depth, tally, initial, initial_problem)
    if not np.any(rheology.yield_stress(np.array([1.0, 1e3])) > 0):
        raise ConfigError(f"geometry.depth: {rheology.name} has no yield stress, so no static zone forms under "
                          "the flow and the depth cannot be chosen automatically; give geometry.depth [m]")
    depth = initial_problem.axes[1].faces[-1] if initial_problem is not None else initial_depth(p.width)
    for _ in range(MAX_DEEPENINGS + 1):
        problem, result = solve_at(heap, solver, rheology, cells, theta_deg, depth, tally, initial,
                                   initial_problem)
        flowing = deepest_yielded_depth(problem, result)
        if not result.converged or flowing <= (1 - STATIC_MARGIN) * depth:
            return problem, result
        initial, initial_problem = result.u, problem
        depth = max(DEEPEN * depth, 2.0 * flowing)
    raise NoSteadyFlowError(
        f"no static zone forms under the flow at theta_deg={theta_deg:g}: material still yields at the base "
        f"of a domain {depth / p.width:.3g} W deep; give geometry.depth to solve a base-limited channel")


def finish(heap, problem, result, tally, extra=None):
    from .heap_diagnostics import full_channel

    full_channel(heap, problem, result)
    result.attrs.update(problem.notes)
    result.attrs.update({"solves": tally.solves, "total_iterations": tally.iterations,
                         "total_linear_solves": tally.linear_solves})
    result.diagnostics, result.profiles = heap.diagnostics(problem, result)
    result.diagnostics.update(extra or {})
    return result


def solve_forward(heap, solver, rheology, cells, theta_deg):
    tally = Tally()
    problem, result = solve_auto_depth(heap, solver, rheology, cells, theta_deg, tally)
    return finish(heap, problem, result, tally)


def solve_inverse(heap, solver, rheology, cells):
    """Find the slope that carries the imposed flow rate."""
    from .heap_diagnostics import flow_rate

    p, m = heap.params, heap.material
    scale = m.d**1.5 * G**0.5
    target = p.flow_rate if p.flow_rate is not None else p.Q_star * scale
    key = "flow_rate" if p.flow_rate is not None else "Q_star"
    shown = p.flow_rate if p.flow_rate is not None else p.Q_star
    limit = rheology.friction_limit()
    # the slope below which the heap is static: the yield friction at the pressure one width down
    p_ref = m.rho * G * p.width
    s_static = float(rheology.yield_stress(np.array(p_ref)) / p_ref)
    s_top = limit if math.isfinite(limit) else max(4 * s_static, 1.0) * 50
    tally = Tally()
    history = []  # (tan theta, Q)

    def evaluate(s, fixed_depth, initial, initial_problem):
        theta = math.degrees(math.atan(s))
        if fixed_depth is None:
            prob, res = solve_auto_depth(heap, solver, rheology, cells, theta, tally, initial, initial_problem)
        else:
            prob, res = solve_at(heap, solver, rheology, cells, theta, fixed_depth, tally, initial, initial_problem)
        if not res.converged:
            return prob, res, None
        q = flow_rate(heap, prob, res.u)
        history.append((s, q))
        return prob, res, q

    lo, f_lo = s_static, -1.0  # a static heap carries no flow (up to creep)
    prob = res = None
    for fraction in BRACKET_STEPS:
        s = s_static + fraction * (s_top - s_static)
        prob, res, q = evaluate(s, p.depth, res.u if res is not None else None, prob)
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
            f"geometry.{key}={shown:g}: no slope below the limiting friction arctan({limit:.5g}) carries this "
            f"flow rate; the largest steady flow rate found is {best:.4g} m^2/s (Q* = {best / scale:.4g}) at "
            f"theta = {math.degrees(math.atan(at)):.3f} deg")
    depth = prob.axes[1].faces[-1]
    best = (prob, res, hi, f_hi)
    for _ in range(MAX_ROOT_ITERATIONS):
        if abs(best[3]) <= p.flow_rate_rtol:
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
             "inverse_converged": bool(abs(f) <= p.flow_rate_rtol)}
    if not extra["inverse_converged"]:
        res.converged = False
        res.attrs["message"] = (f"inverse mode: flow rate matched to {abs(f):.2e} only, "
                                f"not {p.flow_rate_rtol:g}, after {len(history)} solves")
    out = finish(heap, prob, res, tally, extra)
    tried = np.array(history)
    out.profiles["inverse_tan_theta"] = tried[:, 0]
    out.profiles["inverse_flow_rate"] = tried[:, 1]
    out.units["inverse_flow_rate"] = "m^2/s"
    return out
