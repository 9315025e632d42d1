"""The mu(I) law of Jop, Forterre & Pouliquen, Nature 441, 727 (2006), eqs. 1-4.

    mu(I) = mu_s + (mu_2 - mu_s) / (I0/I + 1),    I = |gd| d / sqrt(P / rho_s),
    eta   = mu(I) P / |gd|.

Split as a yield part and a bounded rate part (with ``a = d sqrt(rho_s / P)``, so ``I = a |gd|``):

    eta = mu_s P r(|gd|) + (mu_2 - mu_s) P a / (I0 + a |gd|),

where ``r`` is the regularised ``1/|gd|`` (see :mod:`rheoflow.rheology.regularization`). The material
yields where ``|tau| > mu_s P``; a steady uniform flow exists only for ``mu_s < tan(theta) < mu_2``.
Defaults are the paper's glass-bead values: mu_s = tan 20.9 deg, mu_2 = tan 32.76 deg, I0 = 0.279.
"""
from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from ..schema import StrictModel
from .base import YieldStressLaw, at_pressure
from .wellposedness import FrictionLaw

_TINY = 1e-150


class MuIParams(StrictModel):
    mu_s: float = Field(math.tan(math.radians(20.9)), gt=0, description="static friction coefficient [-]")
    mu_2: float = Field(math.tan(math.radians(32.76)), gt=0, description="limiting friction at large I [-]")
    I0: float = Field(0.279, gt=0, description="inertial-number constant [-]")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.mu_2 > self.mu_s:
            raise ValueError(f"mu_2 ({self.mu_2:g}) must exceed mu_s ({self.mu_s:g})")
        return self


class MuI(FrictionLaw, YieldStressLaw):
    """mu(I) rheology (Jop, Forterre & Pouliquen 2006)."""

    Params = MuIParams

    def friction(self, inertial_number: np.ndarray) -> np.ndarray:
        """mu(I) [-], eq. 1 of the paper."""
        p = self.params
        i = np.asarray(inertial_number, dtype=float)
        return p.mu_s + (p.mu_2 - p.mu_s) * i / (p.I0 + i)

    def friction_derivative(self, inertial_number: np.ndarray) -> np.ndarray:
        """mu'(I) = (mu_2 - mu_s) I0 / (I0 + I)^2 (for the well-posedness criterion)."""
        p = self.params
        return (p.mu_2 - p.mu_s) * p.I0 / (p.I0 + np.asarray(inertial_number, dtype=float)) ** 2

    def inertial_number_for(self, mu: float) -> float:
        """The inverse of mu(I): I such that mu(I) = mu, for mu_s <= mu < mu_2."""
        p = self.params
        return p.I0 * (mu - p.mu_s) / (p.mu_2 - mu)

    def shear_rate(self, stress, pressure):
        """|gd| = I(mu = |tau|/P) sqrt(P/rho_s)/d: 0 below mu_s, inf at or above mu_2."""
        p, m = self.params, self.material
        stress, pressure = np.broadcast_arrays(np.asarray(stress, float), np.asarray(pressure, float))
        with np.errstate(divide="ignore", invalid="ignore"):
            mu = np.where(pressure > 0, stress / pressure, np.inf)
            rate = p.I0 * (mu - p.mu_s) / (p.mu_2 - mu) * np.sqrt(np.maximum(pressure, 0) / m.rho_s) / m.d
        return np.where(mu <= p.mu_s, 0.0, np.where(mu >= p.mu_2, np.inf, rate))

    def friction_limit(self, pressure=None):
        return at_pressure(self.params.mu_2, pressure)

    def yield_stress(self, pressure):
        return self.params.mu_s * np.asarray(pressure, dtype=float)

    # Written with sqrt(P) multiplied through so that P -> 0 (a free surface) stays finite.
    def _parts(self, shear_rate, pressure):
        p, m = self.params, self.material
        pressure = np.maximum(np.asarray(pressure, dtype=float), 0.0)
        dsr = m.d * math.sqrt(m.rho_s)
        denominator = p.I0 * np.sqrt(pressure) + dsr * np.abs(shear_rate) + _TINY
        return p.mu_2 - p.mu_s, dsr, pressure, denominator

    def rate_viscosity(self, shear_rate, pressure):
        dmu, dsr, pressure, den = self._parts(shear_rate, pressure)
        return dmu * dsr * pressure / den

    def rate_viscosity_derivative(self, shear_rate, pressure):
        dmu, dsr, pressure, den = self._parts(shear_rate, pressure)
        return -dmu * dsr**2 * pressure / den**2

    def rate_potential(self, shear_rate, pressure):
        """``int_0^s eta_rate t dt = dmu P (a/b) (x - ln(1 + x))``, ``x = b s/a``, ``a = I0 sqrt(P)``,
        ``b = d sqrt(rho_s)`` (``eta_rate = dmu P b/(a + b s)``); its series below ``x = 1e-3``."""
        p = self.params
        dmu, dsr, pressure, _ = self._parts(shear_rate, pressure)
        a = p.I0 * np.sqrt(pressure)
        s = np.abs(np.asarray(shear_rate, float))
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(a > 0, dsr * s / np.where(a > 0, a, 1.0), 0.0)
            tail = np.where(x < 1e-3, x * x * (0.5 - x / 3.0 + x * x / 4.0), x - np.log1p(np.maximum(x, 1e-3)))
        return dmu * pressure * a / dsr * tail
