"""Exact 1-D velocity profiles by quadrature of the flow curve.

Where the shear stress ``tau(z)`` and the pressure ``P(z)`` of a 1-D flow are known from equilibrium
alone, any law gives the exact profile ``u(z) = u(0) + int_0^z gd(tau(s), P(s)) ds`` with ``gd`` its
inverted flow curve (:meth:`Rheology.shear_rate`). The integral is evaluated by composite
Gauss-Legendre quadrature (``NODES`` points between consecutive output points), far more accurate
than any grid the solvers use.
"""
from __future__ import annotations

import numpy as np

NODES = 12


def integrate_from(lower: float, rate, points: np.ndarray) -> np.ndarray:
    """``int_lower^z rate(s) ds`` at every ``z`` of ``points`` (any order, all >= lower)."""
    points = np.asarray(points, float)
    order = np.argsort(points.ravel())
    ends = np.concatenate([[lower], points.ravel()[order]])
    x, w = np.polynomial.legendre.leggauss(NODES)
    a, b = ends[:-1, None], ends[1:, None]
    s = 0.5 * (b - a) * x + 0.5 * (a + b)
    pieces = (0.5 * (b - a) * w * rate(s)).sum(axis=1)
    out = np.empty(points.size)
    out[order] = np.cumsum(pieces)
    return out.reshape(points.shape)
