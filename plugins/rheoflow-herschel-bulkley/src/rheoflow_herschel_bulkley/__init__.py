"""Herschel-Bulkley visco-plastic fluid (Herschel & Bulkley, Kolloid-Z. 39, 291 (1926)).

    |tau| <= tau_y:  rigid,
    |tau| >  tau_y:  |tau| = tau_y + K |gd|^n,   i.e.  eta = tau_y/|gd| + K |gd|^(n-1),

with yield stress ``tau_y`` [Pa], consistency ``K`` [Pa s^n] and flow index ``n`` [-] (n < 1 shear
thinning, n = 1 Bingham, n > 1 shear thickening). For ``n < 1`` the power-law part diverges as
``|gd| -> 0`` as well, so the configured regularisation bounds both parts: ``1/|gd|`` becomes ``r(|gd|)``
(see rheoflow.rheology.regularization) and ``|gd|^(n-1)`` becomes ``r^(1-n)``.

``yield_stress`` and ``rate_viscosity`` are all a law must write; the analytic derivative and the
closed-form inverse below are optional (rheoflow's defaults are finite differences and a root find),
written because they are exact and cheap, and the contract suite checks them against the defaults.
"""
from __future__ import annotations

import numpy as np
from pydantic import Field

from rheoflow.rheology import YieldStressLaw
from rheoflow.schema import StrictModel

__all__ = ["HerschelBulkley", "HerschelBulkleyParams"]


class HerschelBulkleyParams(StrictModel):
    yield_stress: float = Field(10.0, ge=0, description="yield stress tau_y [Pa]")
    consistency: float = Field(5.0, gt=0, description="consistency K [Pa s^n]")
    n: float = Field(0.5, gt=0, description="flow index n [-]")


class HerschelBulkley(YieldStressLaw):
    """Herschel-Bulkley fluid: |tau| = tau_y + K |gd|^n above the yield stress, rigid below."""

    Params = HerschelBulkleyParams

    def yield_stress(self, pressure):
        return np.full(np.shape(pressure), self.params.yield_stress)

    def rate_viscosity(self, shear_rate, pressure):
        """K r^(1-n), r the regularised 1/|gd| (exactly K |gd|^(n-1) without regularisation)."""
        p = self.params
        r = self.regularization.factor(shear_rate) * np.ones(np.shape(pressure))
        return p.consistency * r ** (1.0 - p.n)

    def rate_viscosity_derivative(self, shear_rate, pressure):
        """Optional: K (1 - n) r^(-n) dr/d|gd| (the default differentiates rate_viscosity numerically)."""
        p = self.params
        r = self.regularization.factor(shear_rate) * np.ones(np.shape(pressure))
        dr = self.regularization.factor_derivative(shear_rate)
        return p.consistency * (1.0 - p.n) * r ** (-p.n) * dr

    def shear_rate(self, stress, pressure):
        """Optional: |gd| = ((|tau| - tau_y)/K)^(1/n) above the yield stress, 0 below (the default
        finds the root of the flow curve)."""
        p = self.params
        excess = np.maximum(np.asarray(stress, float) - p.yield_stress, 0.0) * np.ones(np.shape(pressure))
        return (excess / p.consistency) ** (1.0 / p.n)
