"""The ``Rheology`` interface: an effective viscosity ``eta(|gd|, P)``.

A law maps the shear-rate magnitude ``|gd| = sqrt(gd_ij gd_ij / 2)`` [1/s] and the pressure ``P`` [Pa]
to ``eta`` [Pa s], so that the deviatoric stress is ``tau_ij = eta gd_ij`` and ``|tau| = eta |gd|``
(Jop, Forterre & Pouliquen, Nature 441, 727 (2006), eqs. 2-4). A Newton solver also needs
``d eta / d|gd|``, and exact 1-D profiles need the inverted flow curve ``|gd|(|tau|, P)``. Every array
argument is broadcast; every method is vectorised.

To add a law (see docs/plugins.md): subclass :class:`YieldStressLaw` (laws with a yield stress, which
the configured regularisation bounds; write ``yield_stress`` and ``rate_viscosity``) or
:class:`Rheology` (write ``viscosity`` and ``yield_stress``), give it a pydantic ``Params`` model and
register it under the ``rheoflow.rheologies`` entry point. Derivatives default to accurate finite
differences and the inverse flow curve to a monotone root find (:mod:`.numerics`); override them
where a closed form exists.
"""
from __future__ import annotations

import copy
import functools
import inspect
import math
from abc import ABC, abstractmethod
from dataclasses import replace as _replace
from typing import ClassVar

import numpy as np
from pydantic import BaseModel

from ..schema import Material
from . import numerics
from .regularization import NONE, Regularization


class Rheology(ABC):
    """A constitutive law. Subclasses set ``Params`` and implement the abstract methods (``viscosity``,
    ``yield_stress``); the derivative and the inverse flow curve have numerical defaults."""

    Params: ClassVar[type[BaseModel]]
    registered_name: ClassVar[str | None] = None
    """The name it is registered under (set by :mod:`rheoflow.registry`); None for an unregistered class."""
    needs_regularization: ClassVar[bool] = True
    """False for laws whose viscosity stays bounded as |gd| -> 0 (then no regularisation is applied)."""

    def __init__(self, params: BaseModel, material: Material, regularization: Regularization = NONE):
        self.params = params
        self.material = material
        self.regularization = regularization if self.needs_regularization else NONE

    @property
    def exact_yield(self) -> bool:
        """A law that needs a regularisation given none (``rheology.regularization.kind: none`` on a yield
        stress): its answers come from an exact route (docs/numerics.md, "Exact yield")."""
        return self.needs_regularization and self.regularization.kind == "none"

    @abstractmethod
    def viscosity(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """Effective (regularised) viscosity eta [Pa s]."""

    def viscosity_derivative(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """d eta / d|gd| [Pa s^2], of the regularised viscosity. By default finite differences of
        ``viscosity`` (:func:`.numerics.derivative`, about 1e-12 eta/|gd| on smooth laws); override
        with the analytic derivative where it is cheap."""
        return numerics.derivative(self.viscosity, shear_rate, pressure, self._rate_scale())

    def potential(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """The dissipation potential ``Phi(|gd|, P) = int_0^|gd| eta(t, P) t dt`` [Pa/s] of the
        regularised law, whose derivative in ``|gd|`` is the stress ``eta |gd|`` (the convex energy of
        the P1 problems, docs/numerics.md). By default by quadrature (:func:`.numerics.potential`);
        override with the closed form where it is cheap."""
        return numerics.potential(self.viscosity, shear_rate, pressure, self._potential_scale())

    def _potential_scale(self) -> float:
        """The first quadrature panel of :meth:`potential`: the regularisation scale, or a rate far below
        the law's own (``1e-12 sqrt(g/d)``) for a law without one."""
        return max(self._rate_scale(), 1e-12 * self.material.shear_rate_scale)

    @abstractmethod
    def yield_stress(self, pressure: np.ndarray) -> np.ndarray:
        """Stress |tau| [Pa] below which the material does not flow (0 for a fluid)."""

    def __init_subclass__(cls, **kwargs):
        """A law written for the one-number interface, ``friction_limit(self)``, keeps working: its number
        is taken to hold at every pressure (:func:`pressure_free_limit`)."""
        super().__init_subclass__(**kwargs)
        own = vars(cls).get("friction_limit")
        if own is not None and "pressure" not in inspect.signature(own).parameters:
            cls.friction_limit = pressure_free_limit(own)

    def friction_limit(self, pressure=None):
        """Supremum of |tau|/P as |gd| -> infinity at the pressure ``pressure`` [Pa] (an array: one value
        per point, of its shape); ``inf`` where the stress is unbounded. A stress at or beyond
        ``friction_limit(P) * P`` has no shear rate, and a steady uniform flow down a slope needs
        tan(theta) below the limit at every pressure of the layer (physics.md 5a).

        The limit may depend on the pressure: a cohesive law ``|tau| -> c + mu_2 P`` has ``mu_2 + c/P``,
        which binds at the base of a layer. Without ``pressure`` (None): the infimum over pressures, a
        bound that holds at every depth (``mu_2`` for the cohesive law; the one number of a law whose
        limit does not depend on the pressure). Default: ``inf`` everywhere."""
        return at_pressure(math.inf, pressure)

    def shear_rate(self, stress: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """The unregularised flow curve inverted: |gd| [1/s] >= 0 at which |tau| = ``stress``; 0 where
        ``stress`` is at or below the yield stress, ``inf`` where no finite rate carries it (at or
        beyond ``friction_limit(P) * P``, or where the curve stays below ``stress``). Geometries use it
        for exact 1-D profiles. By default a monotone root find (:func:`.numerics.invert`) of
        ``|tau|(|gd|) - tau_y = stress - tau_y``; laws override it where a closed form exists."""
        law = self.unregularised()
        stress, pressure = np.broadcast_arrays(np.asarray(stress, float), np.asarray(pressure, float))
        excess = stress - law.yield_stress(pressure)
        limit = self.friction_limit(pressure)
        with np.errstate(invalid="ignore"):
            beyond = stress >= np.where(np.isfinite(limit), limit * pressure, np.inf)
        solve = (excess > 0) & ~beyond & np.isfinite(stress)
        rate = np.where(excess > 0, np.inf, np.where(np.isnan(excess), np.nan, 0.0))
        if solve.any():
            rate[solve] = numerics.invert(law._flow_excess, excess[solve], pressure[solve])
        return rate

    def _rate_scale(self) -> float:
        """The rate [1/s] below which a regularised viscosity stops varying (eps; 0 for ``none``)."""
        return self.regularization.eps if self.regularization.kind != "none" else 0.0

    def _flow_excess(self, shear_rate, pressure):
        """|tau| - tau_y(P) [Pa] of this law (called on the unregularised copy): the curve the
        default :meth:`shear_rate` inverts, increasing from 0 at |gd| = 0."""
        return self.stress(shear_rate, pressure) - self.yield_stress(pressure)

    def unregularised(self) -> "Rheology":
        """A copy with the yield divergence left exact (regularisation ``none``, ``1/|gd|``): the flow
        curve itself, as exact profiles and flow curves use it."""
        exact = copy.copy(self)
        exact.regularization = NONE
        return exact

    def extra_fields(self, problem) -> tuple:
        """The unknown fields this law adds to ``problem``, each declared with its equation, solver-free
        (:mod:`rheoflow.rheology.fields`, e.g. a :class:`~rheoflow.rheology.fields.FluidityField`; a
        plugin may return its own discretised :class:`rheoflow.solvers.system.FieldEquation`); () for a
        local viscosity (docs/plugins.md, "A law with a field of its own")."""
        return ()

    @property
    def local(self) -> bool:
        """True for a local viscosity; False for a law with fields of its own, whose answers its flow
        curve alone cannot give (no exact profile by quadrature, no mesh-free homogeneous state)."""
        return type(self).extra_fields is Rheology.extra_fields

    def coupled_viscosity(self, shear_rate, pressure, face_fields: dict):
        """``(eta, d eta/d|gd|, {field: d eta/d field})`` where eta depends on the law's extra fields
        (``face_fields``: their face values); a local law ignores them."""
        return self.viscosity(shear_rate, pressure), self.viscosity_derivative(shear_rate, pressure), {}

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
        return self.registered_name or type(self).__name__


def at_pressure(value: float, pressure):
    """A pressure-independent friction limit as :meth:`Rheology.friction_limit` returns it: ``value``
    itself without a pressure, else an array of ``pressure``'s shape filled with it."""
    return value if pressure is None else np.full(np.shape(pressure), float(value))


def pressure_free_limit(limit):
    """``friction_limit(self)`` of a law that states one number, as ``friction_limit(self, pressure=None)``
    (:meth:`Rheology.__init_subclass__` applies it to such a law)."""
    @functools.wraps(limit)
    def friction_limit(self, pressure=None):
        return at_pressure(limit(self), pressure)
    return friction_limit


class YieldStressLaw(Rheology):
    """``eta = tau_y(P) r(|gd|) + eta_rate(|gd|, P)``, ``r`` the regularised ``1/|gd|``.

    Subclasses give the yield stress and the bounded, rate-dependent part ``eta_rate``; its
    derivative defaults to finite differences and the inverse flow curve to a root find of
    ``eta_rate(|gd|) |gd| = |tau| - tau_y`` (it increases monotonically in |gd| for every law
    rheoflow accepts)."""

    @abstractmethod
    def rate_viscosity(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """The part of eta that stays finite as |gd| -> 0 [Pa s]."""

    def rate_viscosity_derivative(self, shear_rate: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """d eta_rate / d|gd| [Pa s^2]; by default finite differences of ``rate_viscosity``."""
        return numerics.derivative(self.rate_viscosity, shear_rate, pressure, self._rate_scale())

    def potential(self, shear_rate, pressure):
        """``tau_y(P) Psi_eps(|gd|) + Phi_rate(|gd|, P)``: the yield part in closed form
        (:meth:`Regularization.potential`), the rate part by :meth:`rate_potential`."""
        return (self.yield_stress(pressure) * self.regularization.potential(shear_rate)
                + self.rate_potential(shear_rate, pressure))

    def rate_potential(self, shear_rate, pressure):
        """``int_0^|gd| eta_rate(t, P) t dt`` [Pa/s]; by default by quadrature (:func:`.numerics.potential`)."""
        return numerics.potential(self.rate_viscosity, shear_rate, pressure, self._potential_scale())

    def _flow_excess(self, shear_rate, pressure):
        # the excess over the yield stress without the cancellation of tau_y r |gd| - tau_y
        return self.rate_viscosity(shear_rate, pressure) * np.abs(shear_rate)

    def viscosity(self, shear_rate, pressure):
        return (self.yield_stress(pressure) * self.regularization.factor(shear_rate)
                + self.rate_viscosity(shear_rate, pressure))

    def viscosity_derivative(self, shear_rate, pressure):
        return (self.yield_stress(pressure) * self.regularization.factor_derivative(shear_rate)
                + self.rate_viscosity_derivative(shear_rate, pressure))
