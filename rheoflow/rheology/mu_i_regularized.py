"""Partially regularised mu(I) of Barker & Gray, J. Fluid Mech. 828, 5-32 (2017), eqs. 6.3-6.4.

    mu(I) = sqrt( alpha / ln(A_minus / I) )                     for I <  I_1N,
    mu(I) = (mu_s I0 + mu_2 I + mu_inf I^2) / (I0 + I)           for I >= I_1N,
    A_minus = I_1N exp( alpha (I0 + I_1N)^2 / (mu_s I0 + mu_2 I_1N + mu_inf I_1N^2)^2 ),

with ``I = |gd| d / sqrt(P / rho_s)`` and ``eta = mu(I) P / |gd|``. ``I_1N`` is the lower root of the
well-posedness criterion of Barker et al. (2015) for the upper branch (:mod:`.wellposedness`),
computed from the parameters by Brent's method; ``A_minus`` makes mu continuous there. On the lower
branch ``nu = I mu'/mu = mu^2/(2 alpha)``, so the criterion is ``nu (2 alpha - 4 + O(nu))``: the law is
well posed at low I only for ``alpha < 2``. With ``mu_inf = 0`` the upper branch is exactly the
mu(I) law of Jop, Forterre & Pouliquen (2006); ``mu_inf > 0`` keeps it well posed to much higher I and
lets mu grow without bound, so a steady incline flow exists at every slope.

There is no true yield stress: mu -> 0 as I -> 0 and static zones creep (``yield_stress`` is 0, and
``shear_rate`` inverts the flow curve ``|tau| = mu(I) P`` exactly, ``I = A_minus exp(-alpha/mu^2)`` on
the lower branch). The viscosity still diverges, like ``P / (|gd| sqrt(ln(1/|gd|)))``, as |gd| -> 0, so
the law takes the configured regularisation in this way: ``|gd|`` is replaced by the effective rate
``s = 1 / r(|gd|)`` everywhere in ``eta``, inertial number included,

    eta = mu(I(s)) P / s,    d eta / d|gd| = P r'(|gd|) mu(I(s)) (1 - nu(I(s))),

``r`` the regularised ``1/|gd|`` (Bercovier-Engelman: ``s = sqrt(|gd|^2 + eps^2)``; cap: ``s =
max(|gd|, eps)``, which caps eta at its value at ``eps``; Papanastasiou: ``s = |gd| / (1 - exp(-|gd|/eps))``).
Since ``s >= |gd|`` and ``s -> |gd|`` for ``|gd| >> eps`` the flow curve is unchanged above the scale
and ``eta`` is bounded by ``mu(I(eps)) P / eps`` (positive, so Newton starts from rest).
"""
from __future__ import annotations

import math
from functools import cached_property

import numpy as np
from pydantic import Field, model_validator

from ..schema import StrictModel
from . import numerics
from .base import Rheology, at_pressure
from .wellposedness import FrictionLaw, log_slope, lower_root


class MuIRegularizedParams(StrictModel):
    mu_s: float = Field(math.tan(math.radians(20.9)), gt=0, description="static friction coefficient [-]")
    mu_2: float = Field(math.tan(math.radians(32.76)), gt=0, description="friction at large I (mu_inf = 0) [-]")
    I0: float = Field(0.279, gt=0, description="inertial-number constant [-]")
    alpha: float = Field(1.9, gt=0, lt=2, description="low-I regularisation constant [-], below 2")
    mu_inf: float = Field(0.05, ge=0, description="growth of mu at large I [-]")

    @model_validator(mode="after")
    def _consistent(self):
        if not self.mu_2 > self.mu_s:
            raise ValueError(f"mu_2 ({self.mu_2:g}) must exceed mu_s ({self.mu_s:g})")
        if upper_branch_root(self) is None:
            raise ValueError("the upper branch is ill posed for every I in [1e-12, 1e3]: no I_1N exists")
        return self


def _upper(p, i):
    return (p.mu_s * p.I0 + p.mu_2 * i + p.mu_inf * i**2) / (p.I0 + i)


def _upper_derivative(p, i):
    return ((p.mu_2 - p.mu_s) * p.I0 + p.mu_inf * i * (2 * p.I0 + i)) / (p.I0 + i) ** 2


def upper_branch_root(p) -> float | None:
    return lower_root(lambda i: _upper(p, i), lambda i: _upper_derivative(p, i))


class MuIRegularized(FrictionLaw, Rheology):
    """Partially regularised mu(I) (Barker & Gray 2017): well posed at low I, no yield stress."""

    Params = MuIRegularizedParams

    @cached_property
    def I_1N(self) -> float:
        """Lower root of the well-posedness criterion of the upper branch [-]."""
        return upper_branch_root(self.params)

    @cached_property
    def A_minus(self) -> float:
        i = self.I_1N
        return i * math.exp(self.params.alpha / float(_upper(self.params, i)) ** 2)

    @cached_property
    def mu_1N(self) -> float:
        """mu(I_1N), where the two branches meet."""
        return float(_upper(self.params, self.I_1N))

    def friction(self, inertial_number):
        """mu(I) [-], eqs. 6.3-6.4 of Barker & Gray (2017); mu(0) = 0."""
        p, i = self.params, np.asarray(inertial_number, float)
        low = i < self.I_1N
        with np.errstate(divide="ignore", invalid="ignore"):
            lower = np.sqrt(p.alpha / np.log(self.A_minus / np.where(low & (i > 0), i, self.I_1N)))
        return np.where(low, np.where(i > 0, lower, 0.0), _upper(p, i))

    def friction_derivative(self, inertial_number):
        """mu'(I); on the lower branch mu' = mu^3 / (2 alpha I), infinite at I = 0."""
        p, i = self.params, np.asarray(inertial_number, float)
        mu = self.friction(i)
        with np.errstate(divide="ignore", invalid="ignore"):
            lower = mu**3 / (2.0 * p.alpha * i)
        return np.where(i < self.I_1N, np.where(i > 0, lower, np.inf), _upper_derivative(p, i))

    def inertial_number_for(self, mu):
        """The inverse of mu(I) (mu >= 0); inf where mu reaches mu_2 with mu_inf = 0."""
        p, mu = self.params, np.asarray(mu, float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            lower = self.A_minus * np.exp(-p.alpha / mu**2)
            # root of mu_inf I^2 + (mu_2 - mu) I - (mu - mu_s) I0 = 0, written without cancellation
            b = p.mu_2 - mu
            den = b + np.sqrt(b * b + 4 * p.mu_inf * (mu - p.mu_s) * p.I0)
            upper = np.where(den > 0, 2 * (mu - p.mu_s) * p.I0 / den, np.inf)
        return np.where(mu <= 0, 0.0, np.where(mu < self.mu_1N, lower, upper))

    def friction_limit(self, pressure=None):
        return at_pressure(self.params.mu_2 if self.params.mu_inf == 0 else math.inf, pressure)

    def yield_stress(self, pressure):
        return np.zeros(np.shape(pressure))

    def shear_rate(self, stress, pressure):
        """|gd| = I(mu = |tau|/P) sqrt(P/rho_s)/d, exact on both branches."""
        m = self.material
        stress, pressure = np.broadcast_arrays(np.asarray(stress, float), np.asarray(pressure, float))
        with np.errstate(divide="ignore", invalid="ignore"):
            mu = np.where(pressure > 0, stress / pressure, np.inf)
            rate = self.inertial_number_for(mu) * np.sqrt(np.maximum(pressure, 0) / m.rho_s) / m.d
        return np.where(stress <= 0, 0.0, rate)

    def _effective(self, shear_rate, pressure):
        """r(|gd|), mu and nu at I(s), s = 1/r the effective rate, and P clipped at 0."""
        m = self.material
        pressure = np.maximum(np.asarray(pressure, float), 0.0)
        r = self.regularization.factor(shear_rate)
        i = m.d / (r * np.sqrt(np.where(pressure > 0, pressure, 1.0) / m.rho_s))
        return r, self.friction(i), log_slope(self.friction, self.friction_derivative, i), pressure

    def viscosity(self, shear_rate, pressure):
        r, mu, _, pressure = self._effective(shear_rate, pressure)
        return np.where(pressure > 0, mu * pressure * r, 0.0)

    def potential(self, shear_rate, pressure):
        """By quadrature (:func:`~rheoflow.rheology.numerics.potential`), split at the rate where the
        two branches meet (``I = I_1N``), where the friction has a corner."""
        m = self.material
        at = self.I_1N * np.sqrt(np.maximum(np.asarray(pressure, float), 0.0) / m.rho_s) / m.d
        return numerics.potential(self.viscosity, shear_rate, pressure, self._potential_scale(),
                                  kink=self.regularization.rate_of_effective(at))

    def viscosity_derivative(self, shear_rate, pressure):
        _, mu, nu, pressure = self._effective(shear_rate, pressure)
        dr = self.regularization.factor_derivative(shear_rate)
        return np.where(pressure > 0, pressure * dr * mu * (1.0 - nu), 0.0)
