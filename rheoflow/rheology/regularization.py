"""Regularisations of the yield-stress viscosity divergence ``tau_y / |gd|`` (physics.md section 4).

Each replaces ``1/|gd|`` by a bounded factor ``r(|gd|)``, so the yield part of a viscosity is
``tau_y(P) * r(|gd|)``. The scale ``eps`` is a strain rate [1/s]; in the config it is given in units
of the natural shear rate sqrt(g/d) (``rheology.regularization.scale``).

- ``bercovier_engelman``: ``r = 1/sqrt(|gd|^2 + eps^2)`` (Bercovier & Engelman, J. Comput. Phys. 36,
  313 (1980)). Smooth, error O(eps); the default.
- ``papanastasiou``: ``r = (1 - exp(-|gd|/eps)) / |gd|`` (Papanastasiou, J. Rheol. 31, 385 (1987)).
- ``cap``: ``r = 1/max(|gd|, eps)``, i.e. the viscosity capped at ``tau_y/eps``.
- ``none``: ``r = 1/|gd|``: no regularisation. For a law without a yield stress nothing changes; a
  yield-stress law is then solved exactly, rigid zones exactly rigid (:mod:`rheoflow.solvers.exact`,
  docs/numerics.md "Exact yield stress").

Unyielded material creeps at a strain rate of order ``eps``; locate yield surfaces from the stress.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from ..schema import StrictModel, within

Kind = Literal["bercovier_engelman", "papanastasiou", "cap", "none"]

# Below this |gd|/eps the Papanastasiou factor is evaluated from its Taylor series (no 0/0).
_SERIES_BELOW = 1e-4
_TINY = 1e-300


class RegularizationConfig(StrictModel):
    kind: Kind = Field("bercovier_engelman", description="regularisation of the yield divergence; none: the exact "
                                                       "(regularisation-free) solve of a yield-stress law")
    scale: Annotated[float, within(1e-30, 1e3, "sqrt(g/d)")] = Field(
        1e-6, gt=0, description="eps in units of the natural shear rate sqrt(g/d), from 1e-30 to 1e3 (docs/reliability.md)")


@dataclass(frozen=True)
class Regularization:
    """The factor ``r(|gd|)`` standing for ``1/|gd|``, and its derivative, at strain-rate scale ``eps``."""

    kind: Kind
    eps: float  # [1/s]

    def with_eps(self, eps: float) -> "Regularization":
        return replace(self, eps=eps)

    def factor(self, gd: np.ndarray) -> np.ndarray:
        gd = np.abs(gd)
        if self.kind == "bercovier_engelman":
            return 1.0 / np.sqrt(gd * gd + self.eps**2)
        if self.kind == "papanastasiou":
            x = gd / self.eps
            safe = np.maximum(x, _SERIES_BELOW)
            exact = -np.expm1(-safe) / safe
            series = 1.0 - x / 2.0 + x * x / 6.0
            return np.where(x < _SERIES_BELOW, series, exact) / self.eps
        if self.kind == "cap":
            return 1.0 / np.maximum(gd, self.eps)
        return 1.0 / np.maximum(gd, _TINY)

    def factor_derivative(self, gd: np.ndarray) -> np.ndarray:
        """d r / d|gd|."""
        gd = np.abs(gd)
        if self.kind == "bercovier_engelman":
            return -gd / (gd * gd + self.eps**2) ** 1.5
        if self.kind == "papanastasiou":
            x = gd / self.eps
            safe = np.maximum(x, _SERIES_BELOW)
            exact = (safe * np.exp(-safe) + np.expm1(-safe)) / safe**2
            series = -0.5 + x / 3.0 - x * x / 8.0
            return np.where(x < _SERIES_BELOW, series, exact) / self.eps**2
        if self.kind == "cap":
            return np.where(gd > self.eps, -1.0 / np.maximum(gd, self.eps) ** 2, 0.0)
        return -1.0 / np.maximum(gd, _TINY) ** 2

    def potential(self, gd: np.ndarray) -> np.ndarray:
        """``Psi(|gd|) = int_0^|gd| r(t) t dt``, the yield part's dissipation potential per unit yield
        stress: ``sqrt(gd^2 + eps^2) - eps`` (Bercovier-Engelman), ``gd - eps (1 - exp(-gd/eps))``
        (Papanastasiou), ``gd^2/(2 eps)`` below eps and ``gd - eps/2`` above (cap), ``|gd|`` (none);
        each written without cancellation at small ``gd/eps``."""
        gd = np.abs(np.asarray(gd, float))
        e = self.eps
        if self.kind == "bercovier_engelman":
            return gd * gd / (np.sqrt(gd * gd + e * e) + e)
        if self.kind == "papanastasiou":
            x = gd / e
            safe = np.maximum(x, _SERIES_BELOW)
            exact = safe + np.expm1(-safe)
            series = x * x / 2.0 - x**3 / 6.0 + x**4 / 24.0
            return e * np.where(x < _SERIES_BELOW, series, exact)
        if self.kind == "cap":
            return np.where(gd < e, gd * gd / (2 * np.maximum(e, _TINY)), gd - e / 2)
        return gd

    def rate_of_effective(self, rate: np.ndarray) -> np.ndarray:
        """The ``|gd|`` whose effective rate ``1/r(|gd|)`` is ``rate`` (0 where ``rate`` is below the
        smallest effective rate, ``eps``): ``sqrt(rate^2 - eps^2)`` (Bercovier-Engelman), ``rate``
        above eps (cap, none), the root of ``s = rate (1 - exp(-s/eps))`` (Papanastasiou, by Newton)."""
        t = np.abs(np.asarray(rate, float))
        e = self.eps
        if self.kind == "bercovier_engelman":
            return np.sqrt(np.maximum(t * t - e * e, 0.0))
        if self.kind == "papanastasiou":
            s = t.copy()
            for _ in range(30):  # from above: h(s) = s - t (1 - exp(-s/e)) is convex, Newton is monotone
                s = np.maximum(s - (s + t * np.expm1(-s / e)) / (1 - t / e * np.exp(-s / e)), 0.0)
            return np.where(t > e, s, 0.0)
        return np.where(t > e, t, 0.0)

    def describe(self) -> str:
        return "none" if self.kind == "none" else f"{self.kind} (eps = {self.eps:.3g} 1/s)"


NONE = Regularization("none", 0.0)
