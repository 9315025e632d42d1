"""Well-posedness of mu(I)-type laws (Barker, Schaeffer, Bohorquez & Gray, J. Fluid Mech. 779,
794-818 (2015)).

With ``nu = I mu'(I) / mu`` (the log-slope of the friction law), the two-dimensional incompressible
equations with ``eta = mu(I) P / |gd|`` are ill posed (short waves grow without bound, faster on
finer grids) wherever

    C(I) = 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2 > 0.

For the Jop-Forterre-Pouliquen law ``nu -> 0`` as ``I -> 0``, so ``C -> mu_s^2 > 0``: every flow with a
near-static zone has an ill-posed region. ``I_1N`` is the lowest root of ``C``, the start of the
well-posed window. Steady uniform flows (physics.md section 5) remain computable; the flag matters for
transient 2-D flows.

Laws that are a friction function ``mu(I)`` inherit :class:`FrictionLaw` and get the per-cell
``ill_posed`` flag of the result fields.
"""
from __future__ import annotations

import numpy as np


def criterion(mu, nu):
    """C = 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2: positive where the equations are ill posed."""
    mu, nu = np.asarray(mu, float), np.asarray(nu, float)
    return 4.0 * nu**2 - 4.0 * nu + mu**2 * (1.0 - nu / 2.0) ** 2


def log_slope(friction, friction_derivative, inertial_number):
    """nu = I mu'(I)/mu(I), 0 where mu = 0 or I = 0."""
    i = np.asarray(inertial_number, float)
    mu = friction(i)
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = np.where((mu > 0) & (i > 0), i * friction_derivative(i) / mu, 0.0)
    return nu


def lower_root(friction, friction_derivative, lowest=1e-12, highest=1e3, samples=600) -> float | None:
    """I_1N: the smallest I in [lowest, highest] where C(I) changes sign from ill to well posed,
    found on a logarithmic scan and refined by Brent's method; None if C never drops to zero."""
    from scipy.optimize import brentq  # here, not at import: start-up time of the CLI

    def c(i):
        return float(criterion(friction(i), log_slope(friction, friction_derivative, i)))

    grid = np.geomspace(lowest, highest, samples)
    values = np.array([c(i) for i in grid])
    sign_change = np.flatnonzero((values[:-1] > 0) & (values[1:] <= 0))
    if not len(sign_change):
        return None
    k = sign_change[0]
    return brentq(c, grid[k], grid[k + 1], xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200)


class FrictionLaw:
    """Mixin for laws that are a friction function ``|tau| = mu(I) P``: subclasses define
    ``friction(I)`` and ``friction_derivative(I)``; this adds the well-posedness flag."""

    def wellposedness(self, inertial_number):
        """The criterion C(I) of Barker et al. (2015); positive where ill posed."""
        i = np.asarray(inertial_number, float)
        return criterion(self.friction(i), log_slope(self.friction, self.friction_derivative, i))

    def ill_posed(self, inertial_number):
        """Boolean per point: C(I) > 0. Points without a defined I (P = 0) are False."""
        i = np.asarray(inertial_number, float)
        finite = np.isfinite(i)
        with np.errstate(invalid="ignore"):
            return finite & (self.wellposedness(np.where(finite, i, 1.0)) > 0)


def summarise(ill_posed: np.ndarray, mesh: dict) -> tuple[float, str]:
    """Fraction of ill-posed cells and one readable note saying where they are (for diagnostics)."""
    flag = np.asarray(ill_posed, bool)
    fraction = float(np.mean(flag)) if flag.size else 0.0
    if not flag.any():
        return fraction, "well posed (Barker et al. 2015 criterion) in every cell"
    grids = np.meshgrid(*mesh.values(), indexing="ij") if len(mesh) > 1 else list(mesh.values())
    where = ", ".join(f"{name} in [{g[flag].min():.4g}, {g[flag].max():.4g}] m"
                      for name, g in zip(mesh, grids))
    return fraction, (f"ill posed (Barker et al. 2015 criterion) in {100 * fraction:.1f}% of cells, at {where}; "
                      "a transient 2-D run there needs mu_i_regularized or a grid-convergence check")
