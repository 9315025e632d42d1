"""The exact (regularisation-free) yield-stress solve on the annular shear cell (docs/numerics.md "Exact
yield stress", docs/cylindrical.md; physics.md sections 4 and 11): the energy int [Phi + tau_y |gd|] r dr
in the azimuthal shear rate gd = r d(u/r)/dr, solved by the method of multipliers; beyond the yield radius
u = 0 and gd = 0 exactly, the yield radius within a cell of its closed form, second order against the
quadrature for both drives, a stress below yield exactly static; the split-bottom cell refused in one line."""
import math

import numpy as np
import pytest

import rheoflow
from rheoflow.config import load_config

RI, RO, P = 0.02, 0.04, 100.0
LAWS = {"bingham": {"yield_stress": 10.0, "plastic_viscosity": 1.0}, "drucker_prager": {}, "mu_i": {}}


def yield_stress(model):
    law = load_config({"rheology": {"model": model, **LAWS[model]},
                       "geometry": {"kind": "annular_shear", "inner_shear_stress": 1.0}}).build_rheology()
    return float(law.yield_stress(np.array(P)))


def annulus(model, cells, **drive):
    return rheoflow.run({"rheology": {"model": model, **LAWS[model], "regularization": {"kind": "none"}},
                         "geometry": {"kind": "annular_shear", "inner_radius": RI, "outer_radius": RO,
                                      "pressure": P, **drive},
                         "solver": {"cells": cells}})


def assert_rigid_beyond(result, r_y):
    """Cells beyond the closed-form yield radius ``r_y`` are at rest exactly; the support ends within a
    cell of it: the last yielded cell (a face of it yields) borders the rigid zone and holds ``r_y``
    (half a cell from its centre with the exact face stress of a stress drive; a rate drive's torque is
    the grid's)."""
    assert result.converged and result.attrs["exact_method"] == "multipliers"
    r, h = result.mesh["r"], (RO - RI) / len(result.mesh["r"])
    yielded = result.fields["yielded"].astype(bool)
    first = int(np.argmin(yielded))  # the first rigid cell
    assert yielded[:first].all() and not yielded[first:].any()  # one yield surface
    assert abs(r[first - 1] - r_y) <= h, (r[first - 1], r_y)
    rigid = ~yielded
    assert np.all(result.fields["shear_rate"][rigid] == 0.0)  # exactly, not small
    assert np.all(result.u[rigid] == 0.0)  # at rest with the fixed outer wall, exactly
    assert np.all(np.isinf(result.fields["viscosity"][rigid]))
    assert np.all(result.u[:first - 1] > 0)  # (the last yielded cell may sit on the rigid zone: u = 0)


@pytest.mark.parametrize("model", sorted(LAWS))
def test_stress_driven_annulus_is_rigid_beyond_the_yield_radius_and_second_order(model):
    tau_y = yield_stress(model)
    r_y = RI + (RO - RI) / 8  # on a face of every grid below
    tau_i = tau_y * (r_y / RI) ** 2
    errors = []
    for cells in (32, 64, 128):
        result = annulus(model, cells, inner_shear_stress=tau_i)
        assert_rigid_beyond(result, RI * math.sqrt(tau_i / tau_y))  # closed form r_c = R_i sqrt(tau_i/tau_y)
        errors.append(result.diagnostics["l2_error"])
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(order > 1.9) and errors[-1] < 3e-3, (errors, order)  # measured 2.03, 2.01


def test_rate_driven_bingham_annulus_meets_its_closed_form():
    # Bingham: omega(r) = [tau_i R_i^2 (1/r^2 - 1/r_c^2)/2 - tau_y ln(r_c/r)]/eta, so the wall velocity of
    # tau_i = 2 tau_y (r_c = sqrt(2) R_i) is V = R_i [(tau_i - tau_y) - tau_y ln(tau_i/tau_y)]/(2 eta)
    tau_y, eta, tau_i = 10.0, 1.0, 20.0
    V = RI * ((tau_i - tau_y) - tau_y * math.log(tau_i / tau_y)) / (2 * eta)
    errors = []
    for cells in (40, 80, 160):
        result = annulus("bingham", cells, inner_wall_velocity=V)
        assert_rigid_beyond(result, RI * math.sqrt(2.0))
        assert abs(result.diagnostics["inner_shear_stress"] / tau_i - 1) < 30.0 / cells**2  # the torque
        assert abs(result.diagnostics["inner_shear_stress_exact"] / tau_i - 1) < 1e-10  # the quadrature
        errors.append(result.diagnostics["l2_error"])
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(order > 1.6), (errors, order)  # the yield radius is off the faces here: measured 1.9, 2.0


@pytest.mark.parametrize("model", ["mu_i", "bingham"])
def test_rate_driven_granular_annulus_converges_to_the_quadrature(model):
    tau_y = yield_stress(model)
    r_y = RI + (RO - RI) / 8
    probe = annulus(model, 8, inner_shear_stress=tau_y * (r_y / RI) ** 2)
    V = probe.diagnostics["inner_wall_velocity_exact"]
    errors = []
    for cells in (32, 64, 128):
        result = annulus(model, cells, inner_wall_velocity=V)
        assert_rigid_beyond(result, r_y)
        errors.append(result.diagnostics["l2_error"])
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(order > 1.9), (errors, order)  # measured 1.99, 1.99 (mu(I)); 2.00, 2.00 (Bingham)


@pytest.mark.parametrize("model, fraction", [("bingham", 0.9), ("mu_i", 0.99)])
def test_stress_below_yield_leaves_the_annulus_exactly_static(model, fraction):
    result = annulus(model, 100, inner_shear_stress=fraction * yield_stress(model))
    assert result.converged and result.attrs["exact_method"] == "multipliers"
    assert np.all(result.u == 0.0) and np.all(result.fields["shear_rate"] == 0.0)
    assert not result.fields["yielded"].any() and result.diagnostics["inner_wall_velocity"] == 0.0


def test_split_bottom_exact_is_refused_in_one_line(cli, tmp_path):
    from pathlib import Path

    config = Path(__file__).resolve().parents[1] / "configs" / "split_bottom" / "mu_i_fenistein.yaml"
    out = tmp_path / "s.h5"
    code, _, err = cli("run", config, "--set", "rheology.regularization.kind=none", "-o", out)
    assert code == 2 and not out.exists() and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "split_bottom" in lines[0] and "kind: none" in lines[0]
