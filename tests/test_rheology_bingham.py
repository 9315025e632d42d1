"""Bingham film down an incline (physics.md 5a): plug thickness, profile, grid convergence, and the
regularisation error shrinking with its scale for every regularisation."""
import math

import numpy as np
import pytest

import rheoflow

G, RHO, THETA, H = 9.81, 0.6 * 2500.0, math.radians(25.0), 0.01
TAU_Y, ETA_P = 10.0, 1.0
F = RHO * G * math.sin(THETA)  # driving force per volume [N/m^3]
PLUG = TAU_Y / F  # plug thickness [m]
EPS_UNIT = math.sqrt(G / 0.53e-3)  # sqrt(g/d) [1/s]


def film(z):
    """u = (f/(2 eta_p)) (2 h0 z - z^2) below h0 = h - tau_y/f, the plug velocity above."""
    h0 = H - PLUG
    zc = np.minimum(z, h0)
    return F / (2 * ETA_P) * (2 * h0 * zc - zc**2)


def run(cells, kind="bercovier_engelman", scale=1e-6, rtol=1e-7):
    cont = [10 ** (-k / 2) for k in range(2, 13)]  # half-decade continuation: plugs need gentle steps
    return rheoflow.run({
        "rheology": {"model": "bingham", "yield_stress": TAU_Y, "plastic_viscosity": ETA_P,
                     "regularization": {"kind": kind, "scale": scale}},
        "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": H},
        "solver": {"cells": cells, "rtol": rtol, "continuation": cont, "max_iterations": 400}})


def test_plug_thickness_from_the_stress_criterion():
    result = run(200, scale=1e-4)
    yielded = result.fields["yielded"].astype(bool)
    dz = H / 200
    # flowing from the base up to the yield surface, rigid above it
    first_rigid = np.argmin(yielded)
    assert yielded[:first_rigid].all() and not yielded[first_rigid:].any()
    assert abs((200 - first_rigid) * dz - PLUG) <= dz


def test_profile_converges_at_second_order():
    grids = (10, 20, 40, 80)
    errors = []
    for cells in grids:
        result = run(cells)
        assert result.converged
        exact = film(result.mesh["z"])
        errors.append(math.sqrt(np.mean((result.u - exact) ** 2) / np.mean(exact**2)))
    order = -np.polyfit(np.log(grids), np.log(errors), 1)[0]  # the yield surface moves within cells
    assert errors[-1] < 1e-4 and order > 1.8, (errors, order)


# Unyielded material creeps at about eps, so the plug velocity is off by c * eps * plug thickness:
# in the plug x = tau/tau_y runs from 0 to 1 and the creep rate is eps x/sqrt(1 - x^2)
# (Bercovier-Engelman), -eps ln(1 - x) (Papanastasiou), eps x (cap): c = 1, 1, 1/2.
@pytest.mark.parametrize("kind, c, scales", [("bercovier_engelman", 1.0, (1e-2, 1e-3, 1e-4)),
                                             ("papanastasiou", 1.0, (1e-2, 1e-3, 1e-4)),
                                             ("cap", 0.5, (1e-2, 3e-3, 1e-3))])
def test_plug_velocity_error_shrinks_with_the_scale(kind, c, scales):
    plug_velocity = float(film(np.array([H]))[0])
    errors = []
    for scale in scales:
        result = run(200, kind, scale, rtol=1e-9)
        assert result.converged and result.attrs["regularization_kind"] == kind
        errors.append(result.u[-1] - plug_velocity)
    errors = np.array(errors)
    assert np.all(errors > 0) and np.all(np.diff(errors) < 0), errors  # creep only adds velocity
    predicted = c * np.array(scales) * EPS_UNIT * PLUG
    np.testing.assert_allclose(errors, predicted, rtol=0.1)
