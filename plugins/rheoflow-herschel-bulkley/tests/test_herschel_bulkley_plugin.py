"""The plugin's own tests: the rheoflow contract suite (one line), and the analytic film."""
import math

import numpy as np
import pytest

import rheoflow
from rheoflow import registry
from rheoflow.errors import ConfigError
from rheoflow.testing import RheologyContract

G = 9.81


class TestHerschelBulkleyContract(RheologyContract):
    name = "herschel_bulkley"


class TestShearThickening(RheologyContract):
    name = "herschel_bulkley"
    params = {"yield_stress": 5.0, "consistency": 0.2, "n": 1.5}


def test_registered_from_the_plugin_distribution():
    (entry,) = [e for e in registry.rheologies.entries() if e.name == "herschel_bulkley"]
    assert entry.package == "rheoflow-herschel-bulkley"


@pytest.mark.parametrize("bad, key", [({"n": 0.0}, "n"), ({"n": -1.0}, "n"),
                                      ({"yield_stress": -1.0}, "yield_stress"), ({"consistency": 0.0}, "consistency")])
def test_bad_values_name_the_key(bad, key):
    with pytest.raises(ConfigError, match=rf"^rheology\.{key}: "):
        rheoflow.run({"rheology": {"model": "herschel_bulkley", **bad}})


def film(z, h, theta, rho, tau_y, k, n):
    """Herschel-Bulkley film (closed form): f = rho g sin(theta), h0 = h - tau_y/f,
    u = n/(n+1) (f/K)^(1/n) [h0^(1+1/n) - (h0 - z)^(1+1/n)] below h0, the plug velocity above."""
    f = rho * G * math.sin(theta)
    h0 = h - tau_y / f
    m = 1.0 + 1.0 / n
    return n / (n + 1) * (f / k) ** (1 / n) * (h0**m - np.maximum(h0 - z, 0.0) ** m)


# For n > 1 the profile is less smooth at the yield surface (u'' ~ (h0 - z)^(1/n - 1) is singular),
# so the observed order drops below 2 there.
@pytest.mark.parametrize("n, least_order", [(0.5, 1.8), (1.5, 1.4)])
def test_incline_film_matches_the_closed_form_and_converges(n, least_order):
    errors = []
    grids = (20, 40, 80, 160)
    for cells in grids:
        result = rheoflow.run({"rheology": {"model": "herschel_bulkley", "yield_stress": 10.0, "consistency": 5.0,
                                            "n": n, "regularization": {"scale": 1e-6}},
                               "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01},
                               "solver": {"cells": cells, "rtol": 1e-7}})
        assert result.converged
        m = result.config["material"]
        exact = film(result.mesh["z"], 0.01, math.radians(25.0), m["phi"] * m["rho_s"], 10.0, 5.0, n)
        errors.append(np.sqrt(np.mean((result.u - exact) ** 2) / np.mean(exact**2)))
    # the yield surface sits anywhere inside a cell, so single ratios scatter: fit the slope
    order = -np.polyfit(np.log(grids), np.log(errors), 1)[0]
    assert errors[-1] < 1e-4 and order > least_order, (errors, order)


def test_runs_from_yaml_with_the_cli(tmp_path, capsys):
    from pathlib import Path

    from rheoflow.cli import main

    example = Path(__file__).parents[1] / "examples" / "hb_incline.yaml"
    out = tmp_path / "hb.h5"
    assert main(["run", str(example), "-o", str(out)]) == 0
    assert "herschel_bulkley" in capsys.readouterr().out
    saved = rheoflow.load(out)
    assert saved.attrs["rheology"] == "herschel_bulkley" and saved.converged
    assert saved.attrs["regularization_kind"] == "bercovier_engelman"
