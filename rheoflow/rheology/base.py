"""The ``Rheology`` interface: an effective viscosity ``eta(|gd|, P)``.

A law maps the shear-rate magnitude ``|gd| = sqrt(gd_ij gd_ij / 2)`` [1/s] and the pressure ``P`` [Pa]
to ``eta`` [Pa s], so that the deviatoric stress is ``tau_ij = eta gd_ij`` and ``|tau| = eta |gd|``
(Jop, Forterre & Pouliquen, Nature 441, 727 (2006), eqs. 2-4). A Newton solver also needs
``d eta / d|gd|``. Every array argument is broadcast; every method is vectorised.

To add a law (see docs/plugins.md): subclass :class:`YieldStressLaw` (laws with a yield stress, which
the configured regularisation bounds) or :class:`Rheology`, give it a pydantic ``Params`` model and
register it under the ``rheoflow.rheologies`` entry point.
"""
from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from dataclasses import replace as _replace
from typing import ClassVar

import numpy as np
from pydantic import BaseModel

from ..schema import Material
from .regularization import NONE, Regularization


class Rheology(ABC):
    """A constitutive law. Subclasses set ``Params`` and implement the abstract methods."""

    Params: ClassVar[type[BaseModel]]
    needs_regularization: ClassVar[bool] = True
    """False for laws whose viscosity stays bounded as |gd| -> 0 (then no regularisation is applied)."""

    def __init__(self, params: BaseModel, material: Material, regularization: Regularization = NONE):
        self.params = params
        self.material = material
        self.regularization = regularization if self.needs_regularization else NONE

    @abstractmethod
    def viscosity(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """Effective (regularised) viscosity eta [Pa s]."""

    @abstractmethod
    def viscosity_derivative(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """d eta / d|gd| [Pa s^2], of the regularised viscosity."""

    @abstractmethod
    def yield_stress(self, pressure: np.ndarray) -> np.ndarray:
        """Stress |tau| [Pa] below which the material does not flow (0 for a fluid)."""

    def friction_limit(self) -> float:
        """Supremum of |tau|/P as |gd| -> infinity at fixed P; ``inf`` where the stress is unbounded.

        A steady uniform flow down a slope needs tan(theta) below it (physics.md 5a)."""
        return math.inf

    def shear_rate(self, stress: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """The unregularised flow curve inverted: |gd| [1/s] at which |tau| = ``stress``; 0 where
        ``stress`` is at or below the yield stress, ``inf`` where no finite rate carries it.
        Geometries use it for exact 1-D profiles; laws override it where a closed form exists."""
        raise NotImplementedError(f"{self.name} has no inverse flow curve")

    def ill_posed(self, inertial_number: np.ndarray) -> np.ndarray | None:
        """Per point, True where the 2-D equations are ill posed (Barker et al., J. Fluid Mech. 779,
        794 (2015)); None for laws that are not a friction function mu(I), where the criterion does
        not apply. mu(I)-type laws inherit :class:`~rheoflow.rheology.wellposedness.FrictionLaw`."""
        return None

    def stress(self, shear_rate, pressure) -> np.ndarray:
        """|tau| = eta |gd| [Pa]."""
        return self.viscosity(shear_rate, pressure) * np.abs(shear_rate)

    def with_eps(self, eps: float) -> "Rheology":
        """A copy at another regularisation scale eps [1/s] (continuation)."""
        other = copy.copy(self)
        other.regularization = _replace(self.regularization, eps=eps) if self.needs_regularization else NONE
        return other

    def describe(self) -> str:
        values = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in self.params.model_dump().items())
        return f"{self.name}({values})"

    @property
    def name(self) -> str:
        return getattr(type(self), "registered_name", type(self).__name__)


class YieldStressLaw(Rheology):
    """``eta = tau_y(P) r(|gd|) + eta_rate(|gd|, P)``, ``r`` the regularised ``1/|gd|``.

    Subclasses give the yield stress and the bounded, rate-dependent part ``eta_rate``."""

    @abstractmethod
    def rate_viscosity(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """The part of eta that stays finite as |gd| -> 0 [Pa s]."""

    @abstractmethod
    def rate_viscosity_derivative(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """d eta_rate / d|gd|."""

    def shear_rate(self, stress, pressure):
        """Inverse of ``tau_y + eta_rate(|gd|) |gd|`` by bracketing and bisection (it increases
        monotonically in |gd| for every law rheoflow accepts)."""
        stress, pressure = np.broadcast_arrays(np.asarray(stress, float), np.asarray(pressure, float))
        excess = stress - self.yield_stress(pressure)
        flowing = excess > 0

        def over(gd):
            return self.rate_viscosity(gd, pressure) * gd - excess

        lo, hi = np.zeros(stress.shape), np.ones(stress.shape)
        for _ in range(400):  # grow the bracket
            short = flowing & (over(hi) < 0) & np.isfinite(hi)
            if not short.any():
                break
            lo, hi = np.where(short, hi, lo), np.where(short, hi * 4.0, hi)
        unbounded = flowing & (over(hi) < 0)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            below = over(mid) < 0
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return np.where(flowing, np.where(unbounded, np.inf, 0.5 * (lo + hi)), 0.0)

    def viscosity(self, shear_rate, pressure):
        return (self.yield_stress(pressure) * self.regularization.factor(shear_rate)
                + self.rate_viscosity(shear_rate, pressure))

    def viscosity_derivative(self, shear_rate, pressure):
        return (self.yield_stress(pressure) * self.regularization.factor_derivative(shear_rate)
                + self.rate_viscosity_derivative(shear_rate, pressure))
