"""Bingham visco-plastic fluid (Bingham, Fluidity and Plasticity, McGraw-Hill, 1922).

    |tau| <= tau_y:  rigid (|gd| = 0),
    |tau| >  tau_y:  eta = eta_p + tau_y / |gd|,

with ``tau_y`` the yield stress [Pa] and ``eta_p`` the plastic viscosity [Pa s]. The yield part
``tau_y/|gd|`` is bounded by the configured regularisation (``rheology.regularization``; see
:mod:`rheoflow.rheology.regularization`). On an incline the surface plug has the thickness
``tau_y / (rho g sin(theta))`` (physics.md 5a).
"""
from __future__ import annotations

import numpy as np
from pydantic import Field

from ..schema import StrictModel
from .base import YieldStressLaw


class BinghamParams(StrictModel):
    yield_stress: float = Field(10.0, ge=0, description="yield stress tau_y [Pa]")
    plastic_viscosity: float = Field(1.0, gt=0, description="plastic viscosity eta_p [Pa s]")


class Bingham(YieldStressLaw):
    """Bingham fluid: eta = eta_p + tau_y/|gd| above the yield stress tau_y, rigid below."""

    Params = BinghamParams

    def yield_stress(self, pressure):
        return np.full(np.shape(pressure), self.params.yield_stress)

    def rate_viscosity(self, shear_rate, pressure):
        return np.full(np.broadcast(shear_rate, pressure).shape, self.params.plastic_viscosity)

    def rate_viscosity_derivative(self, shear_rate, pressure):
        return np.zeros(np.broadcast(shear_rate, pressure).shape)

    def rate_potential(self, shear_rate, pressure):
        """``eta_p |gd|^2 / 2``."""
        return 0.5 * self.params.plastic_viscosity * np.square(shear_rate) * np.ones(np.shape(pressure))

    def shear_rate(self, stress, pressure):
        """|gd| = (|tau| - tau_y)/eta_p above the yield stress, 0 below."""
        stress = np.asarray(stress, float) * np.ones(np.shape(pressure))
        return np.maximum(stress - self.params.yield_stress, 0.0) / self.params.plastic_viscosity
