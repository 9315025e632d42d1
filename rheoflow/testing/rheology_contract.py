"""Contract tests for a rheology plugin (see :mod:`rheoflow.testing`).

A law must write ``Params``, ``viscosity`` (or, for a :class:`~rheoflow.rheology.base.YieldStressLaw`,
``rate_viscosity``) and ``yield_stress``. The derivatives and the inverse flow curve are optional:
their defaults (:mod:`rheoflow.rheology.numerics`) are used as given, and an override (an analytic
derivative, a closed-form inverse) is checked against them."""
from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest
from pydantic import BaseModel

from .. import registry
from ..config import load_config, validate
from ..errors import ConfigError
from ..rheology import numerics
from ..rheology.base import Rheology, YieldStressLaw
from ..rheology.regularization import Regularization
from ..schema import Material
from .smoke import smoke_run

KINDS = ("bercovier_engelman", "papanastasiou", "cap")
EPS = 1e-2  # regularisation scale of the evaluation tests [1/s]


def out_of_bounds(params_model: type[BaseModel]) -> list[tuple[str, float]]:
    """(field, value) pairs that violate a numeric bound declared on the parameter model
    (``gt``: the bound itself and a value below it; ``ge``: below; ``lt``: the bound; ``le``: above)."""
    cases = []
    for name, info in params_model.model_fields.items():
        for bound in info.metadata:  # pydantic keeps Field(gt=..., ...) as annotated-types objects
            if getattr(bound, "gt", None) is not None:
                cases += [(name, float(bound.gt)), (name, bound.gt - max(1.0, abs(bound.gt)))]
            elif getattr(bound, "ge", None) is not None:
                cases.append((name, bound.ge - max(1.0, abs(bound.ge))))
            elif getattr(bound, "lt", None) is not None:
                cases.append((name, float(bound.lt)))
            elif getattr(bound, "le", None) is not None:
                cases.append((name, bound.le + max(1.0, abs(bound.le))))
    return cases


def overrides(cls: type, method: str) -> bool:
    """True where ``cls`` (or a base of it other than rheoflow's) defines ``method`` itself, i.e. the
    law does not use the default of :class:`Rheology` / :class:`YieldStressLaw`."""
    owner = next(k for k in cls.__mro__ if method in vars(k))
    return owner not in (Rheology, YieldStressLaw)


class RheologyContract:
    """Subclass and set ``name``; optionally ``params`` (values used by the tests, defaults if empty)
    and ``bad_params`` (extra ``(params, key)`` cases that must be refused, naming ``key``)."""

    name: ClassVar[str]
    params: ClassVar[dict] = {}
    bad_params: ClassVar[list[tuple[dict, str]]] = []
    material: ClassVar[Material] = Material()
    pressures: ClassVar[tuple[float, ...]] = (1.0, 30.0, 1e3)  # [Pa], all positive
    shear_rates: ClassVar[np.ndarray] = np.geomspace(1e-4, 1e3, 29)  # [1/s]

    # -- helpers ------------------------------------------------------------------------------------

    @property
    def cls(self):
        return registry.rheologies.get(self.name)

    def law(self, kind: str = "none", eps: float = EPS):
        cls = self.cls
        return cls(cls.Params.model_validate(self.params), self.material, Regularization(kind, eps))

    def kinds(self):
        return KINDS if self.cls.needs_regularization else ("none",)

    def grid(self):
        return np.meshgrid(self.shear_rates, np.asarray(self.pressures, float), indexing="ij")

    # -- schema -------------------------------------------------------------------------------------

    def test_registered_and_documented(self):
        cls = self.cls
        assert cls.registered_name == self.name
        assert issubclass(cls.Params, BaseModel)
        assert (cls.__doc__ or "").strip(), f"{self.name}: the class needs a one-line docstring (rheoflow list)"
        assert any(e.name == self.name for e in registry.rheologies.entries())

    def test_params_round_trip(self):
        params = self.cls.Params.model_validate(self.params)
        assert self.cls.Params.model_validate(params.model_dump()) == params
        cfg = validate({"rheology": {"model": self.name, **self.params}})
        again = load_config(cfg.as_dict())
        assert again.as_dict() == cfg.as_dict()
        assert again.rheology.params == params

    def test_unknown_key_rejected(self):
        with pytest.raises(ConfigError, match=r"rheology\.no_such_parameter: unknown key"):
            validate({"rheology": {"model": self.name, **self.params, "no_such_parameter": 1.0}})

    def test_out_of_bounds_values_rejected(self):
        """Every declared bound is enforced, in one line naming the key; ``bad_params`` cases (cross-field
        checks) may name the section instead."""
        cases = [({**self.params, key: value}, key, (f"rheology.{key}: ",))
                 for key, value in out_of_bounds(self.cls.Params)]
        cases += [({**self.params, **bad}, key, (f"rheology.{key}: ", "rheology: ")) for bad, key in self.bad_params]
        for bad, key, starts in cases:
            with pytest.raises(ConfigError) as err:
                validate({"rheology": {"model": self.name, **bad}})
            message = str(err.value)
            assert message.startswith(starts) and "\n" not in message, f"{bad}: {message!r}"

    def test_wrong_type_rejected(self):
        for key, info in self.cls.Params.model_fields.items():
            if info.annotation is float:
                with pytest.raises(ConfigError, match=rf"rheology\.{key}: .*'not a number'"):
                    validate({"rheology": {"model": self.name, **self.params, key: "not a number"}})

    # -- evaluation ---------------------------------------------------------------------------------

    def test_vectorised_and_broadcast(self):
        for kind in self.kinds():
            law = self.law(kind)
            gd = self.shear_rates[:, None]
            p = np.asarray(self.pressures, float)[None, :]
            for method in (law.viscosity, law.viscosity_derivative):
                table = method(gd, p)
                assert table.shape == (len(self.shear_rates), len(self.pressures))
                one = np.array([[float(method(g, q)) for q in p[0]] for g in gd[:, 0]])
                np.testing.assert_allclose(table, one, rtol=1e-13, atol=0)
            assert np.shape(law.yield_stress(p[0])) == p[0].shape

    def test_viscosity_positive_and_bounded(self):
        for kind in self.kinds():
            law = self.law(kind)
            gd, p = self.grid()
            gd = np.concatenate([np.zeros((1, gd.shape[1])), gd])
            p = np.concatenate([p[:1], p])
            eta = law.viscosity(gd, p)
            assert np.all(np.isfinite(eta)) and np.all(eta > 0), f"{kind}: eta must be finite and positive"

    def test_stress_increases_with_shear_rate(self):
        """A monotone flow curve makes the steady problem elliptic with a unique solution."""
        for kind in self.kinds():
            gd, p = self.grid()
            tau = self.law(kind).stress(gd, p)
            assert np.all(np.diff(tau, axis=0) > 0), f"{kind}: |tau| = eta |gd| must increase with |gd|"

    def test_derivative_matches_finite_differences(self):
        """An analytic derivative (``viscosity_derivative``, or ``rate_viscosity_derivative`` of a
        yield-stress law) agrees with the finite-difference default, for every regularisation kind."""
        cls = self.cls
        parts = [("viscosity", "viscosity_derivative")]
        if issubclass(cls, YieldStressLaw):
            parts.append(("rate_viscosity", "rate_viscosity_derivative"))
        given = [(f, d) for f, d in parts if overrides(cls, d)]
        if not given:
            pytest.skip(f"{self.name} uses the finite-difference derivative (nothing to check it against)")
        if ("viscosity", "viscosity_derivative") not in given:  # the full one is what the solvers use
            given.insert(0, ("viscosity", "viscosity_derivative"))
        for kind in self.kinds():
            law = self.law(kind)
            gd, p = self.grid()
            if kind == "cap":  # kink at |gd| = eps: keep away from it
                gd = np.where(np.abs(gd / EPS - 1) < 0.1, 2 * EPS, gd)
            for value, slope in given:
                f, exact = getattr(law, value), getattr(law, slope)(gd, p)
                floor = law._rate_scale()
                # one-sided candidates accept a branch junction (mu_i_regularized at I_1N)
                candidates = [numerics.derivative(f, gd, p, floor, side) for side in (0, 1, -1)]
                error = np.min([np.abs(c - exact) for c in candidates], axis=0)
                scale = np.abs(f(gd, p)) / gd  # size of d eta / d|gd| for a power-law-like eta
                assert np.all(error <= 1e-6 * np.abs(exact) + 1e-9 * scale), \
                    f"{kind}: {slope} is off the finite differences by up to {np.max(error / scale):.3g} eta/|gd|"

    def test_potential_is_the_stress_integral(self):
        """The dissipation potential ``Phi(|gd|) = int_0^|gd| eta t dt`` (the P1 problems' energy): its
        slope is the stress ``eta |gd|`` (central differences), and a closed form (``potential``, or
        ``rate_potential`` of a yield-stress law) agrees with the quadrature default, for every
        regularisation kind."""
        closed = overrides(self.cls, "potential") or (issubclass(self.cls, YieldStressLaw)
                                                      and overrides(self.cls, "rate_potential"))
        for kind in self.kinds():
            law = self.law(kind)
            gd, p = self.grid()
            if kind == "cap":  # kink at |gd| = eps: keep away from it
                gd = np.where(np.abs(gd / EPS - 1) < 0.1, 2 * EPS, gd)
            h = 1e-4 * gd
            slope = (law.potential(gd + h, p) - law.potential(gd - h, p)) / (2 * h)
            stress = law.stress(gd, p)
            assert np.allclose(slope, stress, rtol=1e-5, atol=0), \
                f"{kind}: d potential/d|gd| is off eta |gd| by up to {np.max(np.abs(slope / stress - 1)):.3g}"
            if closed:
                quadrature = numerics.potential(law.viscosity, gd, p, law._potential_scale())
                assert np.allclose(law.potential(gd, p), quadrature, rtol=1e-5, atol=0), \
                    f"{kind}: the closed-form potential is off the quadrature"

    def test_regularised_converges_to_the_law(self):
        """At fixed |gd| >= 1/s, eta_eps -> eta as eps = 10, 0.1, 0.001 1/s falls."""
        if not self.cls.needs_regularization:
            pytest.skip(f"{self.name} needs no regularisation")
        gd, p = self.grid()
        keep = gd[:, 0] >= 1.0
        gd, p = gd[keep], p[keep]
        exact = self.law("none").viscosity(gd, p)
        for kind in KINDS:
            errors = [np.max(np.abs(self.law(kind, eps).viscosity(gd, p) / exact - 1)) for eps in (1e1, 1e-1, 1e-3)]
            assert errors[0] >= errors[1] >= errors[2] and errors[0] > errors[2], f"{kind}: {errors}"
            assert errors[2] < 1e-3, f"{kind}: {errors}"

    def test_needs_regularization_declared_right(self):
        """True exactly when the unregularised viscosity diverges as |gd| -> 0."""
        law = self.law("none")
        p = np.asarray(self.pressures, float)
        ratio = law.viscosity(1e-10, p) / law.viscosity(1e-5, p)
        if self.cls.needs_regularization:
            assert np.all(ratio > 10), f"declares needs_regularization but eta stays bounded ({ratio})"
        else:
            assert np.all(ratio < 10), f"eta diverges as |gd| -> 0 ({ratio}): set needs_regularization = True"

    def test_yield_stress_consistent_with_viscosity(self):
        """tau_y(P) is the infimum of the unregularised flow curve: |tau| > tau_y(P) whenever |gd| > 0,
        and the excess |tau| - tau_y falls towards 0 as |gd| -> 0 (by at least 5 % from 1e-6 to
        1e-12 1/s: a logarithmic law such as mu_i_regularized approaches it that slowly)."""
        law = self.law("none")
        gd, p = self.grid()
        assert np.all(law.yield_stress(p) >= 0)
        assert np.all(law.stress(gd, p) > law.yield_stress(p)), "flows below its own yield stress"
        pressures = np.asarray(self.pressures, float)
        excess = [law.stress(rate, pressures) - law.yield_stress(pressures) for rate in (1e-6, 1e-12)]
        assert np.all(excess[1] < 0.95 * excess[0]), f"yield_stress is below the flow curve's limit: {excess}"

    def test_inverse_flow_curve(self):
        """``shear_rate`` inverts |tau| = eta |gd| (unregularised), is 0 at and below the yield stress
        and inf at and beyond ``friction_limit(P) * P`` (finite at 0.999 of it), and broadcasts like the
        other methods."""
        law = self.law("none")
        gd, p = self.grid()
        back = law.shear_rate(law.stress(gd, p), p)
        assert back.shape == gd.shape
        np.testing.assert_allclose(back, gd, rtol=1e-7)
        tau_y = law.yield_stress(p)
        for factor in (0.0, 0.999, 1.0):
            rate = law.shear_rate(factor * tau_y, p)
            assert np.all(rate[tau_y > 0] == 0), f"flows at {factor} times its yield stress: {rate}"
        pressures = np.asarray(self.pressures, float)
        limit = np.asarray(law.friction_limit(pressures), float)  # per pressure: it may depend on P
        assert limit.shape == pressures.shape and np.all(limit > 0), f"friction_limit(P) = {limit}"
        finite = np.isfinite(limit)
        if finite.any():
            at = pressures[finite][:, None]
            edge = np.array([1.0, 1.001]) * limit[finite][:, None] * at
            assert np.all(law.shear_rate(edge, at) == np.inf), f"a finite rate at friction_limit(P) * P: {edge}"
            below = law.shear_rate(0.999 * limit[finite] * pressures[finite], pressures[finite])
            assert np.all(np.isfinite(below)), f"friction_limit(P) = {limit} is not the least stress without a rate"
        one = np.array([float(law.shear_rate(t, q)) for t, q in zip(law.stress(gd, p)[::7].ravel(), p[::7].ravel())])
        np.testing.assert_allclose(back[::7].ravel(), one, rtol=1e-12, atol=0)

    def test_closed_form_inverse_matches_the_root_find(self):
        """A law's own ``shear_rate`` (closed form) agrees with the default root find, 0 and inf included."""
        if not overrides(self.cls, "shear_rate"):
            pytest.skip(f"{self.name} uses the default inverse flow curve (nothing to check it against)")
        law = self.law("none")
        gd, p = self.grid()
        tau = law.stress(gd, p)
        tau_y, limit = law.yield_stress(p[:1]), np.asarray(law.friction_limit(p[:1]), float)
        extra = [0.5 * tau_y, tau_y] + ([limit * p[:1], 1.001 * limit * p[:1]] if np.all(np.isfinite(limit)) else [])
        tau = np.concatenate([tau, *extra])
        p = np.broadcast_to(p[:1], tau.shape)
        np.testing.assert_allclose(law.shear_rate(tau, p), Rheology.shear_rate(law, tau, p), rtol=1e-8, atol=0)

    # -- in every scene -----------------------------------------------------------------------------

    @pytest.mark.parametrize("geometry", registry.geometries.names())
    def test_smoke_run_on_every_geometry(self, geometry, tmp_path):
        smoke_run(self.name, geometry, self.params, tmp_path)
