"""Newtonian fluid, ``eta = viscosity``: the null model and the sanity check of every geometry."""
from __future__ import annotations

import numpy as np
from pydantic import Field

from ..schema import StrictModel
from .base import Rheology


class NewtonianParams(StrictModel):
    viscosity: float = Field(1.0, gt=0, description="dynamic viscosity [Pa s]")


class Newtonian(Rheology):
    """Newtonian fluid of constant viscosity; needs no regularisation."""

    Params = NewtonianParams
    needs_regularization = False

    def viscosity(self, shear_rate, pressure):
        return np.full(np.broadcast(shear_rate, pressure).shape, self.params.viscosity)

    def viscosity_derivative(self, shear_rate, pressure):
        return np.zeros(np.broadcast(shear_rate, pressure).shape)

    def potential(self, shear_rate, pressure):
        """``eta |gd|^2 / 2``."""
        return 0.5 * self.params.viscosity * np.square(shear_rate) * np.ones(np.shape(pressure))

    def shear_rate(self, stress, pressure):
        return np.abs(np.asarray(stress, float)) / self.params.viscosity * np.ones(np.shape(pressure))

    def yield_stress(self, pressure):
        return np.zeros(np.shape(pressure))
