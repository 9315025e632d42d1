"""Partially regularised mu(I) (Barker & Gray 2017): I_1N and A_minus from the parameters, agreement
with mu(I) above I_1N, well-posedness over the range of the paper's flows, cold-start Newton solves."""
import math

import numpy as np
import pytest

import rheoflow
from rheoflow.config import load_config

MU_S, MU_2, I0 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279
G, PHI, D = 9.81, 0.6, 0.53e-3


def law(**params):
    return load_config({"rheology": {"model": "mu_i_regularized", **params}}).build_rheology()


def upper(i, mu_inf):
    return (MU_S * I0 + MU_2 * i + mu_inf * i**2) / (I0 + i)


def criterion_by_finite_differences(mu, i):
    """Barker et al. (2015): 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2, nu = d ln mu / d ln I (numerically)."""
    h = 1e-6
    nu = (np.log(mu(i * (1 + h))) - np.log(mu(i * (1 - h)))) / (np.log1p(h) - np.log1p(-h))
    return 4 * nu**2 - 4 * nu + mu(i) ** 2 * (1 - nu / 2) ** 2


@pytest.mark.parametrize("mu_inf", [0.0, 0.05])
def test_I_1N_is_the_lower_root_and_A_minus_makes_mu_continuous(mu_inf):
    rheo = law(mu_inf=mu_inf)
    i1 = rheo.I_1N

    def branch(i):
        return upper(i, mu_inf)

    assert criterion_by_finite_differences(branch, i1 * 0.99) > 0 > criterion_by_finite_differences(branch, i1 * 1.01)
    assert all(criterion_by_finite_differences(branch, i) > 0 for i in np.geomspace(1e-10, i1 * 0.99, 50))
    a_minus = i1 * math.exp(1.9 * (I0 + i1) ** 2 / (MU_S * I0 + MU_2 * i1 + mu_inf * i1**2) ** 2)
    assert rheo.A_minus == pytest.approx(a_minus, rel=1e-12)
    below, above = rheo.friction(np.array([i1 * (1 - 1e-10), i1]))
    assert below == pytest.approx(above, rel=1e-8)


def test_agrees_with_mu_i_above_I_1N():
    regularized = law(mu_inf=0.0)
    original = load_config({"rheology": {"model": "mu_i"}}).build_rheology()
    i = np.geomspace(regularized.I_1N, 100.0, 200)
    np.testing.assert_allclose(regularized.friction(i), original.friction(i), rtol=1e-14)
    # below I_1N it falls (logarithmically) through mu_s to zero instead of stopping at mu_s
    low = np.geomspace(1e-300, regularized.I_1N * 0.999, 40)
    assert np.all(np.diff(regularized.friction(low)) > 0) and regularized.friction(0.0) == 0.0
    assert regularized.friction(1e-12) < MU_S and regularized.friction(1e-300) < 0.06


def test_with_mu_inf_the_upper_branch_grows_by_mu_inf_I2_over_I0_plus_I():
    rheo, i = law(), np.geomspace(0.05, 10.0, 30)
    np.testing.assert_allclose(rheo.friction(i) - upper(i, 0.0), 0.05 * i**2 / (I0 + i), rtol=1e-12)


def test_well_posed_across_the_range_of_the_papers_flows():
    """Criterion <= 0 for every I from 1e-12 to 10 (the paper's flows have I < 1); mu(I) itself is ill
    posed below its I_1N and above about 0.85."""
    i = np.geomspace(1e-12, 10.0, 2000)
    assert np.all(law().wellposedness(i) <= 1e-12)
    assert np.all(criterion_by_finite_differences(law().friction, i[::50]) <= 1e-6)
    original = load_config({"rheology": {"model": "mu_i"}}).build_rheology()
    assert np.all(original.ill_posed(np.geomspace(1e-12, 0.019, 50)))
    assert np.all(original.ill_posed(np.geomspace(0.86, 10.0, 50)))


def bagnold(z, theta, h):
    i_theta = I0 * (math.tan(theta) - MU_S) / (MU_2 - math.tan(theta))
    return 2 / 3 * i_theta / D * math.sqrt(PHI * G * math.cos(theta)) * (h**1.5 - (h - z) ** 1.5)


def test_bagnold_profile_with_mu_inf_zero():
    theta, h = math.radians(25.0), 0.01
    result = rheoflow.run({"rheology": {"model": "mu_i_regularized", "mu_inf": 0.0},
                           "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": h},
                           "solver": {"cells": 100}})
    exact = bagnold(result.mesh["z"], theta, h)
    assert result.converged
    assert math.sqrt(np.mean((result.u - exact) ** 2) / np.mean(exact**2)) < 1e-4


@pytest.mark.parametrize("theta_deg", [21.5, 25.0, 40.0])
def test_newton_from_rest_on_both_branches(theta_deg):
    """21.5 deg sits on the lower branch (I < I_1N), 25 deg on the upper; 40 deg is beyond arctan(mu_2),
    where mu_inf > 0 still gives a steady flow. Compared with the exact quadrature of the flow curve."""
    result = rheoflow.run({"rheology": {"model": "mu_i_regularized"},
                           "geometry": {"kind": "inclined_plane", "theta_deg": theta_deg},
                           "solver": {"cells": 100}})
    assert result.converged and result.attrs["regularization_kind"] == "bercovier_engelman"
    assert result.diagnostics["l2_error"] < 1e-3
    assert not result.fields["ill_posed"].any()


def test_lower_branch_inertial_number_is_A_minus_exp_minus_alpha_over_mu2():
    rheo = law()
    theta = math.radians(21.5)
    i = rheo.inertial_number_for(math.tan(theta))
    assert i == pytest.approx(rheo.A_minus * math.exp(-1.9 / math.tan(theta) ** 2), rel=1e-12)
    assert i < rheo.I_1N
