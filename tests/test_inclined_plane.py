"""Steady flow down an incline against closed-form solutions (physics.md 5a).

The closed forms are written here, independently of the geometry's own quadrature."""
import math

import numpy as np
import pytest

import rheoflow
from rheoflow.errors import NoSteadyFlowError
from rheoflow.schema import G

MU_S, MU_2, I0 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279
D, RHO_S, PHI, H = 0.53e-3, 2500.0, 0.6, 0.01


def solve(theta, cells, **sections):
    config = {"geometry": {"theta_deg": theta, "depth": H}, "solver": {"cells": cells}}
    for key, value in sections.items():
        config.setdefault(key, {}).update(value)
    return rheoflow.run(config)


def bagnold(theta_deg, z):
    t = math.tan(math.radians(theta_deg))
    i_theta = I0 * (t - MU_S) / (MU_2 - t)
    return (2 / 3) * (i_theta / D) * math.sqrt(PHI * G * math.cos(math.radians(theta_deg))) * (H**1.5 - (H - z) ** 1.5)


def rel_l2(u, exact):
    return np.linalg.norm(u - exact) / np.linalg.norm(exact)  # uniform grid: the volume weights cancel


@pytest.mark.parametrize("theta", [21.5, 25.0, 31.0])
def test_bagnold_profile_second_order(theta):
    errors = []
    for n in (25, 50, 100, 200):
        r = solve(theta, n)
        assert r.converged
        errors.append(rel_l2(r.u, bagnold(theta, r.mesh["z"])))
    rates = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all(rates > 1.9), rates
    assert errors[-1] < 1e-4


def test_bagnold_near_both_limits_with_tight_regularisation():
    # a hair above arctan(mu_s) I -> 0; a hair below arctan(mu_2) I -> infinity
    for theta in (21.0, 32.7):
        r = solve(theta, 200, rheology={"regularization": {"scale": 1e-9}})
        assert r.converged
        assert rel_l2(r.u, bagnold(theta, r.mesh["z"])) < 2e-5


def test_geometry_exact_profile_matches_closed_form():
    r = solve(25.0, 50)
    np.testing.assert_allclose(r.profiles["u_exact"], bagnold(25.0, r.mesh["z"]), rtol=1e-10)
    assert r.diagnostics["surface_velocity_exact"] == pytest.approx(bagnold(25.0, H), rel=1e-10)


def test_newtonian_half_poiseuille_second_order():
    eta = 0.5
    theta = 10.0
    f = PHI * RHO_S * G * math.sin(math.radians(theta))
    errors = []
    for n in (20, 40, 80):
        r = solve(theta, n, rheology={"model": "newtonian", "viscosity": eta})
        z = r.mesh["z"]
        errors.append(rel_l2(r.u, f / eta * (H * z - z**2 / 2)))
    rates = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all(np.abs(rates - 2) < 0.05), rates
    assert r.attrs["regularization"] == "none"


def test_flow_rate_and_surface_velocity_diagnostics():
    r = solve(25.0, 400)
    u_s = bagnold(25.0, H)
    q_exact = 0.6 * u_s * H  # int_0^h of h^1.5 - (h - z)^1.5 is 0.6 h^2.5
    assert r.diagnostics["flow_rate"] == pytest.approx(q_exact, rel=1e-5)
    assert r.diagnostics["surface_velocity"] == pytest.approx(u_s, rel=1e-3)
    assert r.diagnostics["Q_star"] == pytest.approx(r.diagnostics["flow_rate"] / (D**1.5 * G**0.5))
    # uniform inertial number and friction tan(theta) everywhere in a Bagnold flow
    np.testing.assert_allclose(r.fields["friction"][5:-5], math.tan(math.radians(25.0)), rtol=1e-3)


def test_static_below_arctan_mu_s_creeps_within_regularisation_bound():
    theta, scale = 20.0, 1e-6
    r = solve(theta, 200, rheology={"regularization": {"scale": scale}})
    assert r.converged
    assert not r.fields["yielded"].any()
    eps = scale * math.sqrt(G / D)
    ratio = math.tan(math.radians(theta)) / MU_S  # |tau| / tau_y, uniform
    # Bercovier-Engelman: mu_s P |gd| / sqrt(|gd|^2 + eps^2) <= |tau| bounds |gd| by eps r / sqrt(1 - r^2)
    bound = H * eps * ratio / math.sqrt(1 - ratio**2)
    assert 0 <= r.u.max() <= bound
    assert "static" in r.diagnostics["notes"]


@pytest.mark.parametrize("theta", [32.76, 33.0, 45.0])
def test_no_steady_flow_at_or_above_arctan_mu_2(theta):
    with pytest.raises(NoSteadyFlowError, match=r"32\.76\d* deg"):
        solve(theta, 50)


def test_no_steady_flow_cli_exit_3_and_no_file(cli, tmp_path):
    out = tmp_path / "r.h5"
    code, _, err = cli("run", "--set", "geometry.theta_deg=34", "-o", out)
    assert code == 3
    assert "critical angle" in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_newton_cold_start_few_tens_of_linear_solves_and_picard_agrees():
    newton = solve(25.0, 200, solver={"rtol": 1e-10})
    assert newton.converged and newton.residual <= 1e-10
    assert newton.attrs["linear_solves"] <= 40
    picard = solve(25.0, 200, solver={"rtol": 1e-10, "strategy": "picard"})
    assert picard.converged and picard.residual <= 1e-10
    assert picard.iterations > 3 * newton.iterations  # linear convergence against quadratic
    np.testing.assert_allclose(picard.u, newton.u, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize("linearization", ["primal", "primal_dual"])
def test_newton_converges_quadratically_at_the_end(linearization):
    r = solve(25.0, 200, solver={"rtol": 1e-10, "linearization": linearization})
    h = r.residual_history
    assert r.attrs["residual_floor"] < 1e-10  # the tolerance is reachable here
    # the last step of the final level squares the residual (up to a constant)
    assert h[-1] < 1e-10 and h[-2] < 1e-5
    assert h[-1] <= 10 * h[-2] ** 1.5


def test_moving_plug_converges_to_the_round_off_floor():
    # a Bingham film: the plug's regularised viscosity is tau_y/eps, so round-off in the residual
    # exceeds the default tolerance; Newton must stop there, say so, and still be accurate
    r = solve(25.0, 200, rheology={"model": "bingham", "yield_stress": 10.0, "plastic_viscosity": 1.0})
    assert r.converged and r.attrs["residual_floor"] > r.attrs["rtol"]
    assert r.residual <= r.attrs["residual_floor"]
    assert "round-off floor" in r.attrs["message"]
    assert r.diagnostics["l2_error"] < 1e-4


@pytest.mark.parametrize("kind", ["bercovier_engelman", "papanastasiou", "cap"])
def test_every_regularisation_solves_bagnold_and_is_recorded(kind):
    r = solve(25.0, 100, rheology={"regularization": {"kind": kind, "scale": 1e-6}})
    assert r.converged
    assert rel_l2(r.u, bagnold(25.0, r.mesh["z"])) < 5e-5
    assert r.attrs["regularization_kind"] == kind
    assert r.attrs["regularization_eps_per_s"] == pytest.approx(1e-6 * math.sqrt(G / D))


def test_picard_is_not_stopped_by_the_floor_estimate_while_it_still_converges():
    # at 2000 cells the (pessimistic) round-off floor lies above rtol; Picard's linear convergence
    # must carry on down to rtol rather than be mistaken for a stall
    r = solve(25.0, 2000, solver={"strategy": "picard", "rtol": 1e-10})
    assert r.attrs["residual_floor"] > 1e-10
    assert r.converged and r.residual <= 1e-10


@pytest.mark.parametrize("scale", [1e-4, 1e-6])
def test_non_smooth_cap_converges_on_a_fine_grid(scale):
    # the cap's kink makes |R| a poor merit function: a monotone line search crawled here for
    # hundreds of steps; the non-monotone one must converge in a few tens
    r = solve(25.0, 1600, rheology={"model": "bingham", "regularization": {"kind": "cap", "scale": scale}})
    assert r.converged and r.iterations <= 60
    assert r.diagnostics["l2_error"] < 5e-5
