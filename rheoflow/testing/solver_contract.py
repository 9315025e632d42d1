"""Contract tests for a steady solver plugin (see :mod:`rheoflow.testing`)."""
from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import pytest

from .. import registry
from ..config import load_config, validate
from ..errors import ConfigError
from ..schema import G

CORE_FIELDS = ("u", "pressure", "shear_rate", "inertial_number", "friction", "viscosity", "shear_stress", "yielded")


class SolverContract:
    """Subclass and set ``name`` (registered under ``rheoflow.solvers``); ``params`` for its settings.
    Checks the result contract and the order of accuracy on the Newtonian film down an incline,
    ``u = rho g sin(theta) (h z - z^2/2) / eta`` (the exact parabola, written here)."""

    name: ClassVar[str]
    params: ClassVar[dict] = {}
    expected_order: ClassVar[float] = 2.0  # of the L2 velocity error on uniform grids

    def run(self, cells: int):
        from ..api import run

        cfg = {"rheology": {"model": "newtonian", "viscosity": 0.5},
               "geometry": {"kind": "inclined_plane", "theta_deg": 30.0, "depth": 0.01},
               "solver": {"backend": self.name, **self.params, "cells": cells}}
        return run(load_config(cfg))

    def test_registered_and_documented(self):
        cls = registry.solvers.get(self.name)
        assert cls.registered_name == self.name
        assert (cls.__doc__ or "").strip()

    def test_unknown_key_rejected(self):
        with pytest.raises(ConfigError, match=r"solver\.no_such_setting: unknown key"):
            validate({"solver": {"backend": self.name, **self.params, "no_such_setting": 1}})

    def test_result_contract(self):
        result = self.run(12)
        assert result.converged
        for name in CORE_FIELDS:
            assert np.shape(result.fields[name]) == (12,), name
        assert len(result.residual_history) >= 1 and np.all(np.isfinite(result.residual_history))
        assert result.attrs["regularization"] == "none"  # the Newtonian law needs none

    def test_order_of_accuracy_on_the_newtonian_film(self):
        errors = []
        for cells in (8, 16, 32):
            result = self.run(cells)
            z = result.mesh["z"]
            rho = result.config["material"]["phi"] * result.config["material"]["rho_s"]
            exact = rho * G * math.sin(math.radians(30.0)) * (0.01 * z - z**2 / 2) / 0.5
            errors.append(math.sqrt(np.mean((result.u - exact) ** 2)) / math.sqrt(np.mean(exact**2)))
        orders = np.log2(np.array(errors[:-1]) / errors[1:])
        assert np.all(orders > self.expected_order - 0.2), f"errors {errors}, observed orders {orders}"
