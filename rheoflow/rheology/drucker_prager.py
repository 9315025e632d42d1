"""Visco-plastic Drucker-Prager material: pressure-dependent yield stress with cohesion, plus a
Newtonian viscosity (Drucker & Prager, Q. Appl. Math. 10, 157 (1952); the visco-plastic form of
physics.md section 3).

    |tau| <= mu_s P + c:  rigid,
    |tau| >  mu_s P + c:  eta = (mu_s P + c) / |gd| + eta_N,

with friction coefficient ``mu_s`` [-], cohesion ``c`` [Pa] and viscosity ``eta_N`` [Pa s]. The
viscosity must be positive: the rate-independent law (``eta_N = 0``) leaves steady velocities
non-unique. mu(I) with ``mu_2 = mu_s`` is this law with ``c = eta_N = 0``. The yield part is bounded
by the configured regularisation. On an incline with ``c = 0`` the profile is the parabola
``u = rho g cos(theta) (tan(theta) - mu_s) (h z - z^2/2) / eta_N`` and the layer is static
for ``tan(theta) <= mu_s`` (physics.md 5a).
"""
from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from ..schema import StrictModel
from .base import YieldStressLaw


class DruckerPragerParams(StrictModel):
    mu_s: float = Field(math.tan(math.radians(20.9)), gt=0, description="friction coefficient [-]")
    cohesion: float = Field(0.0, ge=0, description="cohesion c [Pa]")
    viscosity: float = Field(1.0, gt=0, description="Newtonian viscosity eta_N [Pa s]")


class DruckerPrager(YieldStressLaw):
    """Visco-plastic Drucker-Prager: eta = (mu_s P + c)/|gd| + eta_N above the yield stress."""

    Params = DruckerPragerParams

    def yield_stress(self, pressure):
        p = self.params
        return p.mu_s * np.maximum(np.asarray(pressure, float), 0.0) + p.cohesion

    def rate_viscosity(self, shear_rate, pressure):
        return np.full(np.broadcast(shear_rate, pressure).shape, self.params.viscosity)

    def rate_viscosity_derivative(self, shear_rate, pressure):
        return np.zeros(np.broadcast(shear_rate, pressure).shape)

    def rate_potential(self, shear_rate, pressure):
        """``eta_N |gd|^2 / 2``."""
        return 0.5 * self.params.viscosity * np.square(shear_rate) * np.ones(np.shape(pressure))

    def shear_rate(self, stress, pressure):
        """|gd| = (|tau| - mu_s P - c)/eta_N above the yield stress, 0 below."""
        excess = np.asarray(stress, float) - self.yield_stress(pressure)
        return np.maximum(excess, 0.0) / self.params.viscosity
