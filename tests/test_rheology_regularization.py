"""The configured regularisation is applied, recorded in the result and the resolved config; a law
that needs none (Newtonian) says so and refuses one."""
import math

import h5py
import pytest
import yaml

import rheoflow
from rheoflow.errors import ConfigError

EPS_UNIT = math.sqrt(9.81 / 0.53e-3)


@pytest.mark.parametrize("model", ["bingham", "drucker_prager", "mu_i", "mu_i_regularized"])
@pytest.mark.parametrize("kind", ["bercovier_engelman", "papanastasiou", "cap"])
def test_kind_and_scale_are_recorded(model, kind, tmp_path):
    path = tmp_path / "r.h5"
    result = rheoflow.run({"rheology": {"model": model, "regularization": {"kind": kind, "scale": 1e-3}},
                           "solver": {"cells": 10, "max_iterations": 400}}, output=path)
    assert result.converged
    with h5py.File(path) as f:
        assert f.attrs["regularization_kind"] == kind
        assert f.attrs["regularization_eps_per_s"] == pytest.approx(1e-3 * EPS_UNIT, rel=1e-12)
        assert kind in f.attrs["regularization"]
        resolved = yaml.safe_load(f.attrs["config"])
    assert resolved["rheology"]["regularization"] == {"kind": kind, "scale": 1e-3}


def test_newtonian_needs_none_and_says_so():
    result = rheoflow.run({"rheology": {"model": "newtonian"}, "solver": {"cells": 10}})
    assert result.attrs["regularization"] == "none" and result.attrs["regularization_kind"] == "none"
    assert result.config["rheology"]["regularization"]["kind"] == "none"
    with pytest.raises(ConfigError, match="newtonian has no yield stress and needs no regularisation"):
        rheoflow.run({"rheology": {"model": "newtonian", "regularization": {"kind": "cap"}}})
