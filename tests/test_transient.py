"""The transient backend (``fipy_transient``) against analytic solutions, its own limits and the steady solver.

- Newtonian start-up of a film (Stokes' first problem in a layer), series solution written here:
  ``u = u_s(z) - sum_n 2 f h^2/(eta l_n^3) sin(l_n z/h) exp(-l_n^2 nu t/h^2)``, ``l_n = (n + 1/2) pi``.
- mu(I) start-up on an incline (physics.md 7): the time to reach 99 % of the Bagnold velocity, in units
  of ``(h/d)^1.5 sqrt(d/g)``, is independent of h and converged in grid, time step and regularisation.
"""
import math
import warnings

import h5py
import numpy as np
import pytest

import rheoflow
from rheoflow.config import load_config
from rheoflow.errors import ConfigError
from rheoflow.schema import G
from rheoflow.solvers.fipy_transient import IllPosedWarning

D, RHO = 0.53e-3, 0.6 * 2500.0
ETA, H_FILM, THETA = 1.0, 0.01, 25.0
NU = ETA / RHO
T_FILM = H_FILM**2 / NU  # viscous time of the film


def film_series(z, t, terms=400):
    f = RHO * G * math.sin(math.radians(THETA))
    lam = (np.arange(terms) + 0.5) * np.pi
    steady = f / ETA * (H_FILM * z - z * z / 2)
    modes = 2 * f * H_FILM**2 / ETA * np.sin(np.outer(z, lam) / H_FILM) / lam**3 * np.exp(-lam**2 * NU * t / H_FILM**2)
    return steady - modes.sum(axis=1)


def film(**solver):
    return rheoflow.run({"rheology": {"model": "newtonian", "viscosity": ETA},
                         "geometry": {"kind": "inclined_plane", "theta_deg": THETA, "depth": H_FILM},
                         "solver": {"backend": "fipy_transient", "cells": 400, **solver}})


def rel_error(u, exact):
    return np.linalg.norm(u - exact) / np.linalg.norm(exact)


@pytest.mark.parametrize("scheme, order", [("backward_euler", 1), ("bdf2", 2)])
def test_newtonian_film_start_up_observed_order_in_time(scheme, order):
    t_out, errors = 0.5 * T_FILM, []
    for steps in (10, 20, 40, 80):
        dt = T_FILM / steps
        r = film(scheme=scheme, adaptive=False, dt_initial=dt, dt_max=dt, t_end=t_out, output_times=[t_out],
                 stop_at_steady=False)
        assert r.snapshots["t"][-1] == pytest.approx(t_out, rel=1e-12)
        errors.append(rel_error(r.snapshots["u"][-1], film_series(r.mesh["z"], t_out)))
    rates = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all(rates > order - 0.1), (errors, rates)
    assert np.all(rates < order + 0.4), (errors, rates)


def test_newtonian_film_adaptive_steps_meet_the_tolerance_and_land_on_output_times():
    times = [0.02 * T_FILM, 0.1 * T_FILM, 0.3 * T_FILM]
    worst = []
    for tol in (1e-3, 1e-5):
        r = film(time_rtol=tol, t_end=times[-1], output_times=times)
        np.testing.assert_allclose(r.snapshots["t"], times, rtol=1e-12)
        worst.append(max(rel_error(u, film_series(r.mesh["z"], t)) for u, t in zip(r.snapshots["u"], times)))
        assert np.all(np.diff(r.time["t"]) > 0) and r.attrs["steps"] == len(r.time["t"]) - 1
    assert worst[1] < worst[0] / 5, worst
    assert worst[1] < 2e-4, worst


def test_newtonian_film_reaches_steady_state_and_stops():
    r = film(t_end=100 * T_FILM, steady_rtol=1e-9)
    assert r.attrs["steady_state_reached"] and r.attrs["t_final"] < 100 * T_FILM
    assert r.residual_history[-1] <= 1e-9 and r.converged
    assert rel_error(r.u, r.profiles["u_exact"]) < 1e-5  # the steady half-Poiseuille, to grid accuracy


# -- mu(I) start-up on an incline ---------------------------------------------------------------------

def startup(depth_d, cells=50, time_rtol=1e-5, scale=1e-6, steady=True):
    h = depth_d * D
    unit = (h / D) ** 1.5 * math.sqrt(D / G)
    r = rheoflow.run({"geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": h},
                      "rheology": {"regularization": {"scale": scale}},
                      "solver": {"backend": "fipy_transient", "cells": cells, "t_end": 40 * unit,
                                 "time_rtol": time_rtol, "steady_rtol": 1e-9, "stop_at_steady": steady}})
    return r, unit


def time_to_99_percent(r, unit):
    """First time the top cell reaches 99 % of the Bagnold velocity there, by monotone cubic interpolation."""
    from scipy.interpolate import PchipInterpolator
    from scipy.optimize import brentq

    target = 0.99 * r.profiles["u_exact"][-1]
    t, v = r.time["t"], r.time["surface_velocity"]
    i = int(np.argmax(v >= target))
    assert i > 0, "never reached 99 %"
    curve = PchipInterpolator(t, v)
    return brentq(lambda x: curve(x) - target, t[i - 1], t[i]) / unit


def test_mu_i_start_up_relaxes_to_the_steady_solver_answer():
    r, _ = startup(10)
    steady = rheoflow.run({"geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 10 * D},
                           "solver": {"cells": 50}})
    assert r.attrs["steady_state_reached"]
    assert rel_error(r.u, steady.u) < 1e-6
    v = r.time["surface_velocity"]
    assert np.max(v) < v[-1] * (1 + 1e-4)  # no overshoot beyond the time tolerance


def test_mu_i_start_up_time_is_independent_of_depth():
    t99 = [time_to_99_percent(*startup(depth)) for depth in (10, 40)]
    assert t99[1] == pytest.approx(t99[0], rel=1e-3)
    assert 1.0 < t99[0] < 10.0  # "a few" units (physics.md 7)


def test_mu_i_start_up_time_converges_in_grid():
    t99 = np.array([time_to_99_percent(*startup(10, cells=n, time_rtol=1e-6, steady=False)) for n in (50, 100, 200)])
    diffs = np.abs(np.diff(t99))
    assert diffs[1] < diffs[0] / 2, t99
    assert diffs[1] < 2e-3 * t99[-1], t99


def test_mu_i_start_up_time_converges_in_time_step():
    t99 = np.array([time_to_99_percent(*startup(10, cells=100, time_rtol=tol, steady=False))
                    for tol in (1e-4, 1e-5, 1e-6)])
    diffs = np.abs(np.diff(t99))
    assert diffs[1] < diffs[0] / 3, t99  # BDF2 under error control: about tol^(2/3)
    assert diffs[1] < 3e-3 * t99[-1], t99


def test_mu_i_start_up_time_converges_in_regularisation():
    t99 = np.array([time_to_99_percent(*startup(10, scale=s, steady=False)) for s in (1e-4, 1e-6, 1e-8)])
    assert np.ptp(t99) < 5e-4 * t99[-1], t99


def test_static_slope_stays_at_rest_within_the_regularisation_bound():
    h = 10 * D
    r = rheoflow.run({"geometry": {"kind": "inclined_plane", "theta_deg": 20.0, "depth": h},
                      "solver": {"backend": "fipy_transient", "cells": 50, "t_end": 1.0}})
    # Bercovier-Engelman creep: tau/P = tan(theta) = mu_s gd/sqrt(gd^2 + eps^2) bounds gd (the rate part only slows it)
    eps, ratio = 1e-6 * math.sqrt(G / D), math.tan(math.radians(20.0)) / math.tan(math.radians(20.9))
    creep = eps * ratio / math.sqrt(1 - ratio**2)
    assert r.converged and r.attrs["steady_state_reached"]
    assert 0 < np.max(np.abs(r.u)) <= creep * h
    assert not r.fields["yielded"].any()
    # and the regularisation-error estimate says so, as the steady solver's does: all creep, with a warning
    assert r.diagnostics["regularization_error"] == math.inf
    assert any("all regularisation creep" in w for w in r.warnings), r.warnings


# -- the steady question: a steady stop a plug can meet, and no steady state claimed at t_end ------------

BINGHAM_PLUG = {"rheology": {"model": "bingham", "yield_stress": 30.0},  # plug: the top 64 % of the layer
                "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01}}


def test_a_moving_bingham_plug_reaches_the_steady_stop_before_t_end():
    """The plug's regularised viscosity puts the round-off floor of |R(u)| (1.5e-7 of the forces) above
    steady_rtol = 1e-8: the residual alone never passes (it marched to t_end before), the acceleration
    from the change of u does, and the state is the steady solver's to steady_rtol."""
    r = rheoflow.run({**BINGHAM_PLUG, "solver": {"backend": "fipy_transient", "cells": 100, "t_end": 100.0}})
    steady = rheoflow.run({**BINGHAM_PLUG, "solver": {"cells": 100}})
    assert steady.attrs["message"].startswith("converged to the round-off floor")  # the steady solver's view
    assert r.converged and r.attrs["steady_state_reached"] and r.attrs["t_final"] < 10.0
    assert r.attrs["final_steady_residual"] > r.attrs["steady_rtol"]  # above rtol, within its floor
    assert r.attrs["final_steady_residual"] <= r.attrs["final_residual_floor"]
    assert r.attrs["final_acceleration"] == r.time["acceleration"][-1] <= r.attrs["steady_rtol"]
    assert r.attrs["message"].startswith("steady state at t = ") and not r.warnings
    assert rel_error(r.u, steady.u) < 1e-7
    # regularisation error: the steady solver's estimate, from a march at eps/10 to its steady state
    assert r.diagnostics["regularization_error"] == pytest.approx(steady.diagnostics["regularization_error"],
                                                                  rel=1e-2)


def test_a_start_up_that_ends_at_t_end_short_of_steady_is_not_reported_steady():
    r, unit = startup(10, cells=50, steady=True)
    short = rheoflow.run({"geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 10 * D},
                          "rheology": {"regularization": {"scale": 1e-6}},
                          "solver": {"backend": "fipy_transient", "cells": 50, "t_end": 5 * unit}})
    assert r.attrs["steady_state_reached"] and r.attrs["t_final"] > 5 * unit  # steady only later
    # it did what it was asked (march to t_end: converged, exit 0) but claims no steady state
    assert short.converged and not short.attrs["steady_state_reached"]
    assert short.attrs["t_final"] == pytest.approx(5 * unit, rel=1e-12)
    assert short.attrs["final_acceleration"] > short.attrs["steady_rtol"]
    assert "before steady state" in short.attrs["message"] and "not the steady answer" in short.attrs["message"]
    assert any(w.startswith("no steady state by t_end") for w in short.warnings), short.warnings
    assert "no steady state" in short.summary() and "steady state reached" in r.summary()
    # its regularisation error is not estimated (that re-solves a steady state), and it says why
    assert math.isnan(short.diagnostics["regularization_error"])
    assert "before a steady state" in short.diagnostics["regularization_error_message"]
    assert any("could not be estimated" in w for w in short.warnings)
    assert not short.u[-1] == pytest.approx(r.u[-1], rel=1e-3)  # it really is short of steady


def test_asked_not_to_stop_a_run_says_whether_it_ended_steady_and_does_not_warn():
    r = film(t_end=100 * T_FILM, stop_at_steady=False, dt_max=T_FILM)
    assert r.converged and r.attrs["t_final"] == pytest.approx(100 * T_FILM) and r.attrs["steady_state_reached"]
    assert "in steady state there" in r.attrs["message"] and not r.warnings
    early = film(t_end=0.1 * T_FILM, stop_at_steady=False)
    assert early.converged and not early.attrs["steady_state_reached"] and not early.warnings
    assert "before steady state" in early.attrs["message"]


def test_an_accelerating_layer_is_never_steady():
    """Above the limiting friction (tau/P = 1 > mu_2) nothing stops the acceleration: u grows without
    bound, and the acceleration stays a fixed part of the force (0.36 of it), so no steady state."""
    geometry = {"kind": "simple_shear", "gap": 0.01, "pressure": 100.0, "shear_stress": 100.0}
    r = rheoflow.run({"geometry": geometry, "solver": {"backend": "fipy_transient", "cells": 50, "t_end": 1.0}})
    assert r.converged and not r.attrs["steady_state_reached"]
    v = r.time["surface_velocity"]
    assert np.all(np.diff(v) > 0) and v[-1] > 50 * v[np.searchsorted(r.time["t"], 0.01)]
    assert np.min(r.time["acceleration"]) > 0.1 and any("no steady state" in w for w in r.warnings)
    # the plate's velocity from the flow curve does not exist there: NaN with its reason, not an overflow
    assert np.all(np.isnan(r.time["wall_velocity"])) and "no rate of the flow curve" in r.attrs["undefined"]


def test_simple_shear_start_up_with_gravity_reaches_the_exact_band():
    r = rheoflow.run({"geometry": {"kind": "simple_shear", "gap": 0.01, "pressure": 100.0, "wall_velocity": 0.05,
                                   "gravity": True},
                      "solver": {"backend": "fipy_transient", "cells": 100, "t_end": 50.0, "steady_rtol": 1e-10}})
    steady = rheoflow.run({"geometry": {"kind": "simple_shear", "gap": 0.01, "pressure": 100.0,
                                        "wall_velocity": 0.05, "gravity": True}, "solver": {"cells": 100}})
    assert r.attrs["steady_state_reached"] and "moving top wall" in r.attrs["reduction"]
    assert rel_error(r.u, steady.u) < 1e-6


@pytest.mark.parametrize("gravity", [False, True])
def test_stress_controlled_shear_start_up_reaches_the_flow_curve_profile(gravity):
    """A traction on the top face (``stress`` boundary): the steady state is the exact quadrature profile."""
    geometry = {"kind": "simple_shear", "gap": 0.01, "pressure": 100.0, "shear_stress": 45.0, "gravity": gravity}
    r = rheoflow.run({"geometry": geometry, "rheology": {"regularization": {"scale": 1e-8}},
                      "solver": {"backend": "fipy_transient", "cells": 100, "t_end": 100.0, "steady_rtol": 1e-10}})
    exact = rheoflow.run({"geometry": geometry, "solver": {"cells": 100}})
    assert r.attrs["steady_state_reached"] and "shear stress on the top face" in r.attrs["reduction"]
    # uniform, as equilibrium demands (the top cell's Green-Gauss gradient sees a zero-flux face: skipped)
    np.testing.assert_allclose(r.fields["shear_stress"][:-1], 45.0, rtol=1e-2)  # cell reconstruction, kink at yield
    if gravity:  # a shear band under the plate: second-order FV error at 100 cells
        assert rel_error(r.u, exact.u) < 5e-3
        assert r.diagnostics["wall_velocity"] == pytest.approx(exact.diagnostics["wall_velocity"], rel=2e-2)
    else:  # homogeneous: the linear profile at the rate the 0-D reduction gives
        np.testing.assert_allclose(r.u, exact.diagnostics["shear_rate"] * r.mesh["z"], rtol=1e-6)


# -- 2-D: the heap cross-section and the ill-posed region of mu(I) --------------------------------------

HEAP = {"kind": "heap", "width": 30 * D, "theta_deg": 22.6, "depth": 30 * D}  # fixed depth: one scene for both laws


def heap(model, backend, **solver):
    return rheoflow.run({"rheology": {"model": model}, "geometry": HEAP,
                         "solver": {"backend": backend, "cells": [12, 24], **solver}})


def test_2d_mu_i_heap_start_up_warns_about_the_ill_posed_region_and_reaches_the_steady_heap():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # rheoflow.run records the solver's IllPosedWarning in the result instead
        r = heap("mu_i", "fipy_transient", t_end=100.0, output_times=[0.01])
    assert [w for w in r.warnings if "ill-posed region" in w] == [r.attrs["transient_notes"]]
    steady = heap("mu_i", "fipy", discretization="fv")  # the transient's discretisation (auto: P1 here)
    assert r.attrs["steady_state_reached"] and r.fields["ill_posed"].shape == (12, 24)
    # snapshots describe the same domain as /fields: the half channel solved, mirrored about W/2
    assert r.fields["ill_posed"].any() and r.snapshots["ill_posed"].shape == (1, 12, 24)
    np.testing.assert_array_equal(r.snapshots["u"][0], r.snapshots["u"][0][::-1])
    assert 0 < r.attrs["ill_posed_fraction_max"] <= 1 and "ill-posed" in r.attrs["transient_notes"]
    assert rel_error(r.u, steady.u) < 1e-5
    # the run ends where the steady run does, in every time series that is also a diagnostic
    shared = set(r.time) & set(steady.diagnostics)
    assert shared >= {"surface_velocity_max", "flow_rate", "Q_star"}
    for key in shared:
        assert r.time[key][-1] == pytest.approx(steady.diagnostics[key], rel=1e-5), key
        assert r.time[key][-1] == pytest.approx(r.diagnostics[key], rel=1e-12), key
        assert r.unit(f"/time/{key}") == steady.units[f"/diagnostics/{key}"]
    assert r.unit("/time/flow_rate") == "m^2/s"


def test_2d_barker_gray_runs_the_same_heap_without_warning():
    r = heap("mu_i_regularized", "fipy_transient", t_end=100.0)
    assert not [w for w in r.warnings if "ill-posed" in w]
    assert r.attrs["steady_state_reached"] and not r.fields["ill_posed"].any()
    assert r.attrs["ill_posed_fraction_max"] == 0 and "transient_notes" not in r.attrs


# -- HDF5 and bad input -----------------------------------------------------------------------------

def test_time_series_round_trip_through_hdf5(tmp_path):
    r = film(t_end=0.1 * T_FILM, output_times=[0.0, 0.05 * T_FILM], stop_at_steady=False)
    path = r.save(tmp_path / "film.h5")
    with h5py.File(path) as f:
        assert f["time/t"].maxshape == (None,) and f["time/surface_velocity"].attrs["units"] == "m/s"
        assert f["time/flow_rate"].attrs["units"] == "m^2/s" and f["snapshots/u"].shape == (2, 400)
    back = rheoflow.load(path)
    for key, values in r.time.items():
        np.testing.assert_array_equal(back.time[key], values)
    np.testing.assert_array_equal(back.snapshots["u"], r.snapshots["u"])
    assert np.all(back.snapshots["u"][0] == 0)  # from rest
    # the flow rate of the series is the integral of u over the layer
    np.testing.assert_allclose(back.time["flow_rate"][-1], np.sum(r.u) * H_FILM / 400, rtol=1e-12)


@pytest.mark.parametrize("sets, needle, lines", [
    (["solver.t_end=0"], "solver.t_end", 1),
    (["solver.t_end=-1"], "solver.t_end", 1),
    (["solver.t_end=2", "solver.output_times=[0.5, 3]"], "solver.output_times: [3.0] lie outside [0, t_end = 2]", 1),
    (["solver.output_times=[-0.1]"], "outside", 1),
    (["solver.output_times=[-0.1]", "solver.t_end=-3"], "solver.t_end", 2),  # one line per problem
    (["geometry.kind=simple_shear"], "got neither", 1),
])
def test_bad_transient_input_exits_2_with_one_line_each(cli, sets, needle, lines, tmp_path):
    argv = ["run", "--set", "solver.backend=fipy_transient", "-o", tmp_path / "x.h5"]
    for s in sets:
        argv += ["--set", s]
    code, _, err = cli(*argv)
    assert code == 2 and needle in err and err.count("\n") == lines, err
    assert not (tmp_path / "x.h5").exists()


def test_the_automatic_depth_refuses_a_march_that_did_not_reach_steady_state():
    """Each deepening is decided on the steady flow: a march stopped at t_end short of it is unconverged."""
    geometry = {"kind": "heap", "width": 30 * D, "theta_deg": 22.6}  # no depth: chosen automatically
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllPosedWarning)
        short = rheoflow.run({"geometry": geometry, "solver": {"backend": "fipy_transient", "cells": [12, 24],
                                                               "t_end": 1e-3}})
        enough = rheoflow.run({"geometry": geometry, "solver": {"backend": "fipy_transient", "cells": [12, 24],
                                                                "t_end": 100.0}})
    assert not short.converged and not short.attrs["steady_state_reached"]
    assert short.attrs["message"].startswith("the automatic depth needs the steady flow")
    assert "raise solver.t_end or give geometry.depth" in short.attrs["message"]
    assert enough.converged and enough.attrs["steady_state_reached"]


def test_the_primal_dual_linearization_marches_to_the_same_plug_and_is_recorded():
    """solver.linearization: primal_dual on the transient: each step's Jacobian is the steady primal-dual
    one less a0 M/h, its dual variable carried across steps; the answer is the primal march's."""
    runs = {lin: rheoflow.run({**BINGHAM_PLUG, "solver": {"backend": "fipy_transient", "cells": 40, "t_end": 100.0,
                                                         "linearization": lin}}) for lin in ("primal", "primal_dual")}
    assert all(r.converged and r.attrs["steady_state_reached"] for r in runs.values())
    assert runs["primal_dual"].attrs["newton_linearization"].startswith("primal-dual")
    assert runs["primal"].attrs["newton_linearization"].startswith("primal (exact")
    assert rel_error(runs["primal_dual"].u, runs["primal"].u) < 1e-7
    with pytest.raises(ConfigError, match="solver.linearization: primal_dual needs a yield-stress law"):
        load_config({"rheology": {"model": "newtonian"},
                     "solver": {"backend": "fipy_transient", "linearization": "primal_dual"}})
