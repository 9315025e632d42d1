"""Visco-plastic Drucker-Prager on an incline (physics.md 5a): the parabola for c = 0, a static layer
below arctan(mu_s), and the surface plug that cohesion adds."""
import math

import numpy as np
import pytest

import rheoflow

G, RHO, H, ETA = 9.81, 0.6 * 2500.0, 0.01, 1.0
MU_S = math.tan(math.radians(20.9))
EPS_UNIT = math.sqrt(G / 0.53e-3)


def run(theta_deg, cells=80, cohesion=0.0, scale=1e-6):
    return rheoflow.run({
        "rheology": {"model": "drucker_prager", "mu_s": MU_S, "cohesion": cohesion, "viscosity": ETA,
                     "regularization": {"scale": scale}},
        "geometry": {"kind": "inclined_plane", "theta_deg": theta_deg, "depth": H},
        "solver": {"cells": cells, "rtol": 1e-8}})


def parabola(z, theta):
    """u = rho g cos(theta) (tan(theta) - mu_s) (h z - z^2/2) / eta_N (c = 0)."""
    return RHO * G * math.cos(theta) * (math.tan(theta) - MU_S) * (H * z - z**2 / 2) / ETA


def relative_l2(u, exact):
    return math.sqrt(np.mean((u - exact) ** 2) / np.mean(exact**2))


def test_parabolic_profile_at_second_order():
    errors = []
    for cells in (10, 20, 40, 80):
        result = run(25.0, cells)
        assert result.converged and result.fields["yielded"].all()
        errors.append(relative_l2(result.u, parabola(result.mesh["z"], math.radians(25.0))))
    orders = np.log2(np.array(errors[:-1]) / errors[1:])
    assert errors[-1] < 1e-4 and np.all(orders > 1.9), (errors, orders)


@pytest.mark.parametrize("scale", [1e-4, 1e-6])
def test_static_below_the_friction_angle(scale):
    """tan(theta) < mu_s: nothing yields; the velocity is regularisation creep, bounded by
    eps h x/sqrt(1 - x^2) with x = tan(theta)/mu_s (Bercovier-Engelman creep rate)."""
    theta = math.radians(20.0)
    result = run(20.0, 40, scale=scale)
    assert result.converged and not result.fields["yielded"].any()
    x = math.tan(theta) / MU_S
    bound = scale * EPS_UNIT * H * x / math.sqrt(1 - x * x)
    assert 0 <= result.u.min() and result.u.max() <= bound
    assert "static" in result.summary()


def test_cohesion_adds_a_surface_plug():
    """With c > 0 the layer is a Bingham film of yield stress c under the net force
    f' = rho g cos(theta) (tan(theta) - mu_s): plug c/f' on top, u = f'/(2 eta) (2 h0 z - z^2) below."""
    theta, c, cells = math.radians(25.0), 5.0, 200
    result = run(25.0, cells, cohesion=c, scale=1e-7)
    f = RHO * G * math.cos(theta) * (math.tan(theta) - MU_S)
    h0 = H - c / f
    z = np.minimum(result.mesh["z"], h0)
    assert relative_l2(result.u, f / (2 * ETA) * (2 * h0 * z - z**2)) < 1e-4
    rigid = int(np.sum(result.fields["yielded"] == 0))
    assert abs(rigid * H / cells - c / f) <= H / cells


def test_cohesion_can_hold_the_whole_layer():
    result = run(25.0, 20, cohesion=50.0)  # c/f' = 44 mm > h
    assert not result.fields["yielded"].any() and result.u.max() < 1e-5
