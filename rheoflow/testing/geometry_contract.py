"""Contract tests for a geometry (scene) plugin (see :mod:`rheoflow.testing`)."""
from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import pytest
from pydantic import BaseModel

from .. import registry
from ..config import load_config, validate
from ..errors import ConfigError
from .rheology_contract import out_of_bounds
from .smoke import example_params, smoke_run


class GeometryContract:
    """Subclass and set ``name`` (registered under ``rheoflow.geometries``). A scene whose defaults are
    incomplete (one of two controls must be chosen) declares ``example_params`` on its class."""

    name: ClassVar[str]

    @property
    def cls(self):
        return registry.geometries.get(self.name)

    @property
    def params(self) -> dict:
        return example_params(self.name)

    def test_registered_and_documented(self):
        cls = self.cls
        assert cls.registered_name == self.name and issubclass(cls.Params, BaseModel)
        assert (cls.__doc__ or "").strip(), f"{self.name}: the class needs a one-line docstring (rheoflow list)"
        assert len(cls.default_cells) >= 1 and all(n > 0 for n in cls.default_cells)

    def test_params_round_trip(self):
        cfg = validate({"geometry": {"kind": self.name, **self.params}})
        again = load_config(cfg.as_dict())
        assert again.as_dict() == cfg.as_dict() and again.geometry.params == cfg.geometry.params

    def test_unknown_key_rejected(self):
        with pytest.raises(ConfigError, match=r"geometry\.no_such_parameter: unknown key"):
            validate({"geometry": {"kind": self.name, **self.params, "no_such_parameter": 1.0}})

    def test_out_of_bounds_values_rejected(self):
        for key, value in out_of_bounds(self.cls.Params):
            with pytest.raises(ConfigError) as err:
                validate({"geometry": {"kind": self.name, **self.params, key: value}})
            assert str(err.value).startswith("geometry"), str(err.value)

    def test_smoke_run_with_the_null_model(self, tmp_path):
        """Newtonian, the sanity check of every scene: converged, finite, diagnostics finite numbers."""
        result = smoke_run("newtonian", self.name, tmp_path=tmp_path)
        for key, value in result.diagnostics.items():
            if isinstance(value, float):
                assert math.isfinite(value), f"diagnostic {key} = {value}"
        assert np.all(np.isfinite(result.fields["viscosity"]))
