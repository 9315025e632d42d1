"""The numerical defaults of :class:`~rheoflow.rheology.base.Rheology`: a derivative in ``|gd|`` by
finite differences, and the flow curve inverted by a bracketing root find. A law overrides either
where it has a closed form; the contract suite (:mod:`rheoflow.testing`) checks such overrides
against these.

Derivative: the sixth-order central difference

    f'(x) ~ (f(x+3h) - 9 f(x+2h) + 45 f(x+h) - 45 f(x-h) + 9 f(x-2h) - f(x-3h)) / (60 h),

which is Richardson extrapolation of the central differences at steps h, 2h and 3h (Fornberg, Math.
Comp. 51, 699 (1988)), with the step relative to the rate, ``h = 5e-3 max(|gd|, floor)``: truncation
about ``(h/|gd|)^6`` and rounding about ``1e-13``, both relative to ``eta/|gd|``: about 1e-12 of
``eta/|gd|`` on smooth laws (6e-13 on the built-ins). ``floor`` is the regularisation scale (where a regularised viscosity varies) or 1e-12
1/s. Where ``|gd| < 3h`` (at and next to ``|gd| = 0``) the fifth-order one-sided formula

    f'(x) ~ (-137 f(x) + 300 f(x+h) - 300 f(x+2h) + 200 f(x+3h) - 75 f(x+4h) + 12 f(x+5h)) / (60 h),

``h = 2e-3 floor``, is used instead, so no negative rate is ever evaluated. The six abscissae of
every point go to the law in one vectorised call.

Inverse: ``flow = |tau|(|gd|) - tau_y`` increases from 0 (the contract suite checks it), so in
``x = ln|gd|`` the residual ``ln(flow(e^x) / target)``, nearly linear for power-law-like curves, is
bracketed by ``scipy.optimize.elementwise.bracket_root`` (growing from the Newtonian estimate
``target / flow(1 1/s)``) and solved by ``find_root`` (Chandrupatla, Adv. Eng. Softw. 28, 145
(1997)) to ``|d ln|gd|| <= 1e-14 + 4 eps |ln|gd||``, vectorised over the points.
"""
from __future__ import annotations

import numpy as np

RATE_FLOOR = 1e-12  # [1/s] smallest step scale, for laws without a regularisation scale
_CENTRAL_STEP, _FORWARD_STEP = 5e-3, 2e-3
_CENTRAL = ((-3, -1), (-2, 9), (-1, -45), (1, 45), (2, -9), (3, 1))  # (offset, weight * 60)
_FORWARD = ((0, -137), (1, 300), (2, -300), (3, 200), (4, -75), (5, 12))
_LN_MIN, _LN_MAX = np.log(1e-300), np.log(1e300)  # the rates a root find may try [1/s]
_BRACKET_STEPS = 12  # doublings of the bracket in ln|gd|: far past +-690 from the start


def derivative(f, shear_rate, pressure, floor: float = 0.0, side: int = 0) -> np.ndarray:
    """d f(|gd|, P) / d|gd| by finite differences in ``|gd|`` (see the module docstring); ``floor``
    [1/s] is the rate scale below which the step stops shrinking (the regularisation scale).
    ``side = +1`` or ``-1`` forces the one-sided formula (step ``2e-3 max(|gd|, floor)``) towards
    larger or smaller rates (backward only where it stays at ``|gd| >= 0``), e.g. to take the
    derivative on one side of a branch junction."""
    x = np.abs(np.asarray(shear_rate, float))
    x, pressure = np.broadcast_arrays(x, np.asarray(pressure, float))
    floor = max(float(floor), RATE_FLOOR)
    if side == 0:
        h = _CENTRAL_STEP * np.maximum(x, floor)
        central = x >= 3.0 * h
        h = np.where(central, h, _FORWARD_STEP * floor)
    else:
        h = _FORWARD_STEP * np.maximum(x, floor)
        central = np.zeros(x.shape, bool)
        h = np.where((side < 0) & (x >= 5.0 * h), -h, h)  # a backward formula is a forward one with -h
    offsets = np.stack([np.where(central, c, fw) for (c, _), (fw, _) in zip(_CENTRAL, _FORWARD)])
    points = x + offsets * h
    values = np.asarray(f(points, np.broadcast_to(pressure, points.shape)), float)
    total = np.zeros(x.shape)
    for k, ((_, wc), (_, wf)) in enumerate(zip(_CENTRAL, _FORWARD)):  # a fixed order of summation
        total = total + np.where(central, wc, wf) * values[k]
    return total / (60.0 * h)


def invert(flow, target, pressure) -> np.ndarray:
    """|gd| > 0 with ``flow(|gd|, P) = target`` for 1-D arrays ``target > 0`` and ``pressure``;
    ``flow`` increases from ``flow(0) = 0``. ``inf`` where it stays below ``target`` as far as the
    bracket grows (to 1e300 1/s: the bracket cannot be closed), 0 where it reaches ``target`` already
    at 1e-300 1/s."""
    from scipy.optimize import elementwise  # here, not at import: start-up time of the CLI

    target, pressure = np.broadcast_arrays(np.asarray(target, float), np.asarray(pressure, float))

    def log_ratio(value, t):  # ln(value/t), finite for every finite value >= 0
        return np.log(np.clip(value / t, 1e-300, 1e300))

    def residual(x, t, p):
        return log_ratio(flow(np.exp(np.clip(x, _LN_MIN, _LN_MAX)), p), t)

    args = (target, pressure)
    with np.errstate(all="ignore"):
        # monotone: a curve at the target already at the smallest rate has its root below it
        below = residual(np.full(target.shape, _LN_MIN), target, pressure) >= 0
        guess = -log_ratio(flow(np.ones(target.shape), pressure), target)  # exact for a Newtonian curve
        guess = np.clip(np.where(np.isfinite(guess), guess, 0.0), _LN_MIN, _LN_MAX)
        bracket = elementwise.bracket_root(residual, guess - 0.5, guess + 0.5, args=args,
                                           maxiter=_BRACKET_STEPS)
        root = elementwise.find_root(residual, bracket.bracket, args=args,
                                     tolerances={"xatol": 1e-14, "xrtol": 4 * np.finfo(float).eps})
        rate = np.exp(np.clip(root.x, _LN_MIN, _LN_MAX))
    low, high = bracket.f_bracket
    closed = bracket.success
    rate = np.where(closed, rate, np.where(high < 0, np.inf, np.where(low > 0, 0.0, np.nan)))
    return np.where(below, 0.0, rate)


_GAUSS = np.polynomial.legendre.leggauss(8)


def potential(f, shear_rate, pressure, first: float, kink=None) -> np.ndarray:
    """``int_0^s f(t, P) t dt`` at ``s = |gd|`` (the dissipation potential of a viscosity ``f``) by
    8-point Gauss-Legendre on the panels ``[0, e], [e, 10 e], [10 e, 100 e], ...`` up to ``s``, ``e =
    first`` the rate where the viscosity turns (the regularisation scale): the integrand is smooth on
    each panel (about 1e-6 relative on the built-in laws). ``kink`` (per point, or None) is a rate where
    ``f`` has a corner (a branch junction): the integral is split there, ``[0, k]`` as above and
    ``[k, s]`` on ``[k, 10 k], [10 k, 100 k], ...``; across a corner inside a panel the rule falls to
    about 1e-4. Vectorised over the points; most stop after one or two panels (rigid, creeping)."""
    s, P = np.broadcast_arrays(np.abs(np.asarray(shear_rate, float)), np.asarray(pressure, float))
    shape, s, P = s.shape, s.ravel(), P.ravel()
    if kink is None:
        return _panels(f, np.zeros_like(s), s, P, np.minimum(s, first)).reshape(shape)
    k = np.minimum(s, np.broadcast_to(np.asarray(kink, float), shape).ravel())
    below = _panels(f, np.zeros_like(s), k, P, np.minimum(k, first))
    return (below + _panels(f, k, s, P, np.minimum(s, 10 * k))).reshape(shape)


def _panels(f, lo, end, P, hi) -> np.ndarray:
    """``int_lo^end f t dt``, the first panel ``[lo, hi]``, each next one ending at ten times its start."""
    x, w = _GAUSS
    lo, hi = lo.copy(), hi.copy()
    total = np.zeros_like(lo)
    on = np.flatnonzero(hi > lo)
    while on.size:
        a, b = lo[on], hi[on]
        t = a + 0.5 * (b - a) * (x[:, None] + 1)
        total[on] += 0.5 * (b - a) * (w[:, None] * f(t, np.broadcast_to(P[on], t.shape)) * t).sum(axis=0)
        lo[on], hi[on] = b, np.minimum(end[on], 10 * b)
        on = on[hi[on] > lo[on]]
    return total
