"""The per-cell ill_posed field and the summary note (Barker et al. 2015, physics.md section 6)."""
import math

import h5py
import numpy as np
import pytest

import rheoflow
from rheoflow.rheology.wellposedness import criterion

MU_S, MU_2, I0 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279


def test_criterion_formula():
    assert criterion(0.4, 0.0) == pytest.approx(0.16)  # nu = 0: mu^2 > 0, ill posed
    assert criterion(0.5, 0.5) == pytest.approx(1 - 2 + 0.25 * 0.5625)


def test_bagnold_at_25_deg_is_well_posed_and_at_21_5_deg_is_not(tmp_path):
    """I_theta = I0 (tan - mu_s)/(mu_2 - tan) is 0.133 at 25 deg (inside the well-posed window of the
    paper's parameters, about 0.0193 to 0.85) and 0.0134 at 21.5 deg (below it)."""
    for theta_deg, expect in ((25.0, 0), (21.5, 1)):
        i_theta = I0 * (math.tan(math.radians(theta_deg)) - MU_S) / (MU_2 - math.tan(math.radians(theta_deg)))
        assert (i_theta < 0.0193) == bool(expect)
        result = rheoflow.run({"geometry": {"theta_deg": theta_deg}, "solver": {"cells": 40}},
                              output=tmp_path / f"{theta_deg}.h5")
        assert np.all(result.fields["ill_posed"] == expect)
        assert result.diagnostics["ill_posed_fraction"] == expect
        text = result.summary()
        assert ("ill posed" in text and "100.0% of cells" in text) if expect else "well posed" in text
        with h5py.File(tmp_path / f"{theta_deg}.h5") as f:
            assert f["fields/ill_posed"].attrs["units"] == "1"
            assert np.all(f["fields/ill_posed"][()] == expect)


@pytest.mark.parametrize("model", ["newtonian", "bingham", "drucker_prager"])
def test_laws_that_are_not_mu_of_I_carry_no_flag(model):
    result = rheoflow.run({"rheology": {"model": model}, "solver": {"cells": 20, "rtol": 1e-8}})
    assert "ill_posed" not in result.fields and "ill_posed_fraction" not in result.diagnostics
