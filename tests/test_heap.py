"""The heap between rough sidewalls (Jop, Forterre & Pouliquen 2006): exact Newtonian duct flow with its
observed order, grid convergence, the width-free scaling, half = full channel, the inverse mode, the
hard slopes, other laws in the scene, and bad input."""
import math

import numpy as np
import pytest

import rheoflow
from rheoflow.errors import ConfigError, NoSteadyFlowError
from rheoflow.registry import rheologies
from rheoflow.schema import G

D = 0.53e-3
W = 142 * D
FAST = {"rtol": 1e-8, "continuation": [1e-2, 1e-4], "level_rtol": 0.1}


def heap(cells, solver=None, rheology=None, **geometry):
    config = {"geometry": {"kind": "heap", **geometry}, "solver": {"cells": list(cells), **FAST, **(solver or {})}}
    if rheology:
        config["rheology"] = rheology
    return rheoflow.run(config)


# -- Newtonian open channel = half of a closed duct W x 2H (series solution) -------------------------

def duct_series(y, z, width, depth, force, viscosity, terms=401):
    """Laminar flow in a rectangular duct (e.g. White, Viscous Fluid Flow, sect. 3-3.3), written for the
    open channel 0 < y < W, 0 < z < H whose free surface z = H is the duct's centre plane."""
    u = np.zeros(np.broadcast(y, z).shape)
    for n in range(1, terms, 2):
        k = n * math.pi / width
        u += (np.sin(k * y) / n**3 * (1 - np.cosh(k * (z - depth)) / np.cosh(k * depth)))
    return 4 * force * width**2 / (viscosity * math.pi**3) * u


def test_newtonian_channel_matches_duct_series_at_second_order():
    depth, theta, viscosity = 0.5 * W, 10.0, 2.0
    force = 0.6 * 2500 * G * math.sin(math.radians(theta))
    errors = []
    for n in (8, 16, 32):
        r = heap((2 * n, n), rheology={"model": "newtonian", "viscosity": viscosity},
                 theta_deg=theta, depth=depth)
        assert r.converged and r.fields["u"].shape == (2 * n, n)
        y, z = np.meshgrid(r.mesh["y"], r.mesh["z"], indexing="ij")
        exact = duct_series(y, z, W, depth, force, viscosity)
        errors.append(np.sqrt(np.mean((r.u - exact) ** 2)) / np.sqrt(np.mean(exact**2)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 2e-3
    assert np.all(orders > 1.8), orders


def test_newtonian_flow_rate_matches_series():
    depth, viscosity = 0.5 * W, 2.0
    r = heap((64, 32), rheology={"model": "newtonian", "viscosity": viscosity}, theta_deg=10.0, depth=depth)
    force = 0.6 * 2500 * G * math.sin(math.radians(10.0))
    total = sum(4 * force * W**2 / (viscosity * math.pi**3) / n**3 * (2 * W / (n * math.pi))
                * (depth - W / (n * math.pi) * math.tanh(n * math.pi * depth / W)) for n in range(1, 401, 2))
    assert r.diagnostics["flow_rate"] == pytest.approx(total / W, rel=2e-3)


def test_newtonian_needs_an_explicit_depth():
    with pytest.raises(ConfigError, match="geometry.depth: newtonian has no yield stress"):
        heap((8, 8), rheology={"model": "newtonian"}, theta_deg=10.0)


# -- the paper's scene ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fig3():
    return rheoflow.run("configs/heap/jop2006_fig3.yaml")


def test_fig3_scene_contract(fig3):
    d, prof = fig3.diagnostics, fig3.profiles
    assert fig3.converged and fig3.residual <= 1e-8
    assert fig3.fields["u"].shape == (72, 80) and len(fig3.mesh["y"]) == 72
    # full channel: mirror-symmetric about the centre plane, zero on the walls
    assert np.allclose(fig3.u, fig3.u[::-1])
    assert fig3.mesh["y"][0] + fig3.mesh["y"][-1] == pytest.approx(W)
    for key in ("surface_velocity_max", "flow_rate", "Q_star", "Q_tilde", "V_tilde", "flowing_thickness_max",
                "h_over_W", "theta_deg", "domain_depth", "creep_flow_rate_estimate"):
        assert np.isfinite(d[key]), key
    assert d["Q_star"] == pytest.approx(d["flow_rate"] / (D**1.5 * G**0.5))
    assert d["surface_velocity_max"] == pytest.approx(prof["surface_velocity_profile"].max())
    # the flowing layer is thicker at the centre than at the walls, and a static zone lies under it
    h = prof["flowing_thickness_profile"]
    # (centre over the third column: FV 1.57, P1 1.47 at 72 x 80; 1.68, 1.67 at 144 x 160)
    assert h[35] == pytest.approx(d["flowing_thickness_max"]) and h[35] > 1.4 * h[2] > 0
    assert d["flowing_thickness_max"] < 0.5 * d["domain_depth"] and not d["base_limited"]
    assert d["creep_relative"] < 1e-3
    # the stress criterion: yielded cells sit above the reported yield surface
    excess = fig3.fields["shear_stress"][35] - 0.38186 * fig3.fields["pressure"][35]
    depth_below_surface = d["domain_depth"] - fig3.mesh["z"]
    assert np.all(excess[depth_below_surface < h[35] - 0.02 * W] > 0)
    assert np.all(excess[depth_below_surface > h[35] + 0.02 * W] <= 0)


def test_grid_convergence_of_the_fig3_scene():
    q, v = [], []
    for n in (12, 24, 48):
        d = heap((2 * n, n), theta_deg=22.6, depth=W).diagnostics
        q.append(d["Q_star"])
        v.append(d["V_tilde"])
    for series in (q, v):
        first, second = abs(series[1] - series[0]), abs(series[2] - series[1])
        assert second < 0.5 * first, series  # differences shrink at better than first order


def test_width_scaling_collapses_v_tilde_and_q_tilde():
    """mu(I) has no length scale but d, which drops out under V~ and Q~ (physics.md 5b)."""
    values = []
    for w_over_d in (16.5, 55, 140, 546):
        d = heap((24, 24), theta_deg=23.0, width=w_over_d * D).diagnostics
        values.append((d["V_tilde"], d["Q_tilde"], d["h_over_W"], d["domain_depth"] / d["width"]))
    values = np.array(values)
    assert np.ptp(values[:, 3]) == 0  # the automatic depth scales with W too
    for column in values[:, :2].T:  # eps is fixed in units of sqrt(g/d), so the collapse is not exact
        assert np.ptp(column) < 1e-3 * abs(column.mean()), column
    # the yield surface from the regularised stress moves with eps relative to the flow's shear rates
    # (which grow like sqrt(W/d)), so h/W collapses only to the regularisation accuracy
    assert np.ptp(values[:, 2]) < 0.1 * values[:, 2].mean()


def test_half_and_full_channel_agree():
    half = heap((16, 24), theta_deg=24.0, depth=W)
    full = heap((16, 24), theta_deg=24.0, depth=W, symmetry=False)
    assert half.u.shape == full.u.shape == (16, 24)
    assert np.max(np.abs(half.u - full.u)) < 1e-6 * np.max(full.u)
    for key in ("flow_rate", "surface_velocity_max", "flowing_thickness_max"):
        assert half.diagnostics[key] == pytest.approx(full.diagnostics[key], rel=1e-6)


def test_inverse_mode_recovers_the_slope_of_a_forward_run():
    forward = heap((16, 24), theta_deg=22.9, depth=W)
    inverse = heap((16, 24), flow_rate=forward.diagnostics["flow_rate"], depth=W)
    d = inverse.diagnostics
    assert inverse.converged and d["inverse_converged"]
    assert d["theta_deg"] == pytest.approx(22.9, abs=1e-4)
    assert d["flow_rate"] == pytest.approx(forward.diagnostics["flow_rate"], rel=1e-5)
    assert 2 <= d["inverse_iterations"] == len(inverse.profiles["inverse_flow_rate"]) <= 25


def test_inverse_mode_with_q_star_and_automatic_depth():
    r = heap((16, 24), Q_star=20.0)
    assert r.converged and r.diagnostics["Q_star"] == pytest.approx(20.0, rel=1e-5)
    assert math.atan(0.38186) < math.radians(r.diagnostics["theta_deg"]) < math.atan(0.64347)


def test_flow_rate_no_slope_can_carry():
    with pytest.raises(NoSteadyFlowError, match="largest steady flow rate found is .* at theta"):
        heap((8, 8), Q_star=1e9, depth=2 * W)


def test_flow_rate_below_the_creep_floor_is_refused_after_one_solve(cli, tmp_path):
    # a regularised static heap creeps (physics.md 5b): no slope carries less than that creep
    out = tmp_path / "r.h5"
    code, _, err = cli("run", "configs/heap/jop2006_fig3.yaml", "--set", "geometry.theta_deg=null",
                       "--set", "geometry.Q_star=0.001", "--set", "solver.cells=[8,12]", "-o", out)
    assert code == 2 and not out.exists() and len(err.strip().splitlines()) == 1
    assert "below the creep floor" in err and "theta = 20.9 deg" in err and "Q* = " in err
    floor = float(err.split("Q* = ")[1].split(")")[0])
    assert 0.001 < floor < 0.1


# -- hard cases (physics.md section 8) -------------------------------------------------------------

@pytest.mark.parametrize("theta", [21.0, 22.6, 30.0, 32.5])
def test_hard_slopes_converge_with_a_static_base(theta):
    r = heap((16, 24), theta_deg=theta, surface_grading=4.0)
    d = r.diagnostics
    assert r.converged and r.residual <= 1e-8
    assert not d["static"] and not d["base_limited"] and d["flow_rate"] > 0


def test_thickness_and_flow_grow_with_the_slope():
    ds = [heap((16, 24), theta_deg=t, surface_grading=4.0).diagnostics for t in (21.0, 22.6, 30.0, 32.5)]
    for key in ("Q_star", "h_over_W", "V_tilde"):
        assert np.all(np.diff([d[key] for d in ds]) > 0), key


def test_below_the_yield_slope_the_heap_is_static():
    r = heap((16, 24), theta_deg=20.0)
    d = r.diagnostics
    assert r.converged and d["static"]
    assert d["flow_rate"] < 2 * d["creep_flow_rate_estimate"]  # creep only, bounded by the regularisation


def test_at_the_limiting_friction_there_is_no_steady_flow(cli):
    with pytest.raises(NoSteadyFlowError, match="critical angle arctan"):
        heap((8, 8), theta_deg=33.0)
    code, _, err = cli("run", "configs/heap/jop2006_fig3.yaml", "--set", "geometry.theta_deg=33", "-o", "/nonexistent/x.h5")
    assert code == 3 and "no steady uniform flow" in err


# -- every registered law runs in the scene ---------------------------------------------------------

@pytest.mark.parametrize("model", rheologies.names())
def test_every_registered_rheology_runs_in_the_heap(model):
    r = heap((8, 12), rheology={"model": model}, theta_deg=24.0, depth=W)
    assert r.converged, r.attrs.get("message")
    assert np.all(np.isfinite(r.u)) and r.diagnostics["flow_rate"] >= 0


# -- bad input ------------------------------------------------------------------------------------

@pytest.mark.parametrize("override, message", [
    ("geometry.width=0", "geometry.width: Input should be greater than 0"),
    ("geometry.depth=-1", "geometry.depth: Input should be greater than 0"),
    ("solver.cells=[3, 80]", "at least 4 cells in each direction"),
    ("solver.cells=[71, 80]", "must be even on a half-channel run"),
    ("geometry.flow_rate=0.001", "give one of theta_deg, flow_rate, Q_star, not theta_deg and flow_rate"),
])
def test_bad_input_is_one_line_exit_2(cli, tmp_path, override, message):
    out = tmp_path / "x.h5"
    code, _, err = cli("run", "configs/heap/jop2006_fig3.yaml", "--set", override, "-o", out)
    assert code == 2 and message in err and err.count("\n") == 1
    assert not out.exists()


def test_result_file_round_trip(fig3, tmp_path):
    path = fig3.save(tmp_path / "fig3.h5")
    back = rheoflow.load(path)
    assert np.array_equal(back.u, fig3.u) and np.array_equal(back.mesh["y"], fig3.mesh["y"])
    assert back.units["/diagnostics/flowing_thickness_profile"] == "m"
    assert back.units["/diagnostics/surface_velocity_profile"] == "m/s" and back.units["/fields/u"] == "m/s"
    assert back.diagnostics["theta_deg"] == 22.6 and back.attrs["geometry"] == "heap"


def test_graded_grid_matches_duct_series():
    depth, viscosity = 0.5 * W, 2.0
    force = 0.6 * 2500 * G * math.sin(math.radians(10.0))
    r = heap((32, 16), rheology={"model": "newtonian", "viscosity": viscosity}, theta_deg=10.0, depth=depth,
             surface_grading=3.0)
    dz = np.diff(np.concatenate([[0.0], 0.5 * (r.mesh["z"][1:] + r.mesh["z"][:-1]), [depth]]))
    assert dz[0] > 2 * dz[-1]  # graded toward the free surface
    y, z = np.meshgrid(r.mesh["y"], r.mesh["z"], indexing="ij")
    exact = duct_series(y, z, W, depth, force, viscosity)
    assert np.sqrt(np.mean((r.u - exact) ** 2)) < 5e-3 * np.sqrt(np.mean(exact**2))


def test_resolved_config_of_an_inverse_run_validates_to_itself():
    from rheoflow.config import load_config

    cfg = load_config("configs/heap/jop2006_fig3.yaml", ["geometry.theta_deg=null", "geometry.Q_star=15.2"])
    again = load_config(__import__("yaml").safe_load(cfg.to_yaml()))
    assert again.to_yaml() == cfg.to_yaml() and again.geometry.params.inverse


@pytest.mark.slow
def test_picard_baseline_reaches_the_newton_answer():
    newton = heap((12, 16), theta_deg=22.6, depth=W)
    picard = heap((12, 16), theta_deg=22.6, depth=W, solver={"strategy": "picard"})
    assert picard.converged and picard.iterations > 20 * newton.iterations
    assert picard.diagnostics["Q_star"] == pytest.approx(newton.diagnostics["Q_star"], rel=1e-6)


@pytest.mark.slow
def test_large_grid_beyond_int32_jacobian_keys_converges():
    # 160 x 320 half-channel cells: the Jacobian's (row, column) keys pass 2^31
    r = heap((320, 320), theta_deg=22.6, depth=W)
    assert r.converged
    coarse = heap((160, 160), theta_deg=22.6, depth=W)
    assert abs(r.diagnostics["V_tilde"] / coarse.diagnostics["V_tilde"] - 1) < 1e-2


def test_max_flowing_thickness_ignores_a_one_cell_spike_at_a_wall():
    """The stated criterion (heap_diagnostics.thickest_off_the_walls): the largest h(y) off the two columns
    that touch a sidewall. At 576 x 640 the stress criterion reached 35.4 d in the wall cell, 12.5 d next
    to it, while the centre's is 34.8 d; a synthetic profile shaped like it gives the centre's value."""
    from rheoflow.geometry.heap_diagnostics import flowing_thickness, thickest_off_the_walls
    from rheoflow.problem import Axis

    y = np.linspace(0.0, 1.0, 41)
    arch = 34.8 * (1 - (2 * y - 1) ** 2) ** 0.25 + 1.0  # 1 d at the walls, 35.8 d at the centre
    spiked = arch.copy()
    spiked[0] = 60.0  # the wall cell alone
    assert thickest_off_the_walls(spiked) == thickest_off_the_walls(arch) == arch.max() < spiked.max()
    assert thickest_off_the_walls([5.0, 7.0]) == 7.0  # fewer than three columns: all of them
    # through the stress criterion itself: a column of cells whose excess stays positive far down
    z_axis = Axis.uniform("z", 1.0, 50)
    excess = np.tile(z_axis.centres - 0.7, (9, 1))  # yields above z = 0.7: h = 0.3 in every column
    excess[-1] = z_axis.centres - 0.05  # the wall column yields down to z = 0.05
    h = flowing_thickness(excess, z_axis)
    assert h[-1] == pytest.approx(0.95) and thickest_off_the_walls(h) == pytest.approx(0.3)


def test_max_flowing_thickness_of_a_heap_is_its_centre_value(fig3):
    h = fig3.profiles["flowing_thickness_profile"]
    assert fig3.diagnostics["flowing_thickness_max"] == h[1:-1].max() == h.max()  # the paper's scene: no spike
