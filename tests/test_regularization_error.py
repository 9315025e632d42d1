"""The a-posteriori regularisation error (physics.md 4a): within a factor 3 of the true one where the
truth is known (exact Bagnold and Bingham profiles; the same grid at a far smaller eps), and the
warning line and root attribute ``warnings`` exactly when it exceeds 1e-2."""
import math

import numpy as np
import pytest

import rheoflow
from rheoflow.drivers.regularization_error import WARN_ABOVE

G, RHO = 9.81, 0.6 * 2500.0
HALF_DECADES = [10 ** (-k / 2) for k in range(2, 17)]  # plugs need gentle continuation steps


def incline(law, theta, scale, cells=200, **solver):
    return rheoflow.run({"rheology": {**law, "regularization": {"scale": scale}},
                         "geometry": {"kind": "inclined_plane", "theta_deg": theta, "depth": 0.01},
                         "solver": {"cells": cells, "rtol": 1e-10, "continuation": HALF_DECADES,
                                    "max_iterations": 400, **solver}})


def ratio_to_exact(result):
    d = result.diagnostics
    true = abs(d["flow_rate"] / d["flow_rate_exact"] - 1)
    return d["regularization_error"] / true, true


@pytest.mark.parametrize("theta, scale", [(25.0, 1e-2), (21.5, 1e-3), (21.0, 1e-4)])
def test_bagnold_estimate_within_factor_3_of_the_exact_error(theta, scale):
    result = incline({"model": "mu_i"}, theta, scale)
    ratio, true = ratio_to_exact(result)
    assert true > 1e-3  # the regularisation, not the grid (Bagnold at 200 cells: ~1e-6), makes the error
    assert 1 / 3 < ratio < 3, (ratio, true)


@pytest.mark.parametrize("fraction, scale", [(0.5, 1e-3), (0.9, 1e-4), (0.99, 1e-3)])
def test_bingham_film_estimate_within_factor_3_of_the_exact_error(fraction, scale):
    """Yield stress a fraction of the arrest value rho g sin(theta) h: the plug fills that fraction;
    0.99 at eps = 1e-3 is 30 times the answer in creep (the estimate goes down to eps/1000)."""
    tau_y = fraction * RHO * G * math.sin(math.radians(25.0)) * 0.01
    result = incline({"model": "bingham", "yield_stress": tau_y, "plastic_viscosity": 1.0}, 25.0, scale)
    ratio, true = ratio_to_exact(result)
    assert true > 1e-3 and 1 / 3 < ratio < 3, (ratio, true)


def same_grid_truth(config, scale, reference=1e-9):
    """The estimate at ``scale`` and the relative change of the main observable down to ``reference``."""
    def at(s):
        cfg = {**config, "rheology": {**config["rheology"], "regularization": {"scale": s}}}
        return rheoflow.run(cfg)

    coarse, fine = at(scale), at(reference)
    name = coarse.diagnostics["regularization_error_observable"]
    return coarse.diagnostics["regularization_error"], abs(coarse.diagnostics[name] / fine.diagnostics[name] - 1)


@pytest.mark.parametrize("config, scale", [
    ({"rheology": {"model": "drucker_prager", "cohesion": 5.0, "viscosity": 0.5},
      "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01}}, 1e-3),
    ({"rheology": {"model": "mu_i"},
      "geometry": {"kind": "simple_shear", "gap": 0.01, "pressure": 100.0, "wall_velocity": 0.05, "gravity": True}},
     1e-4),
    ({"rheology": {"model": "mu_i"}, "geometry": {"kind": "heap", "theta_deg": 22.6, "depth": 0.07526}}, 1e-3),
])
def test_estimate_within_factor_3_of_a_far_smaller_eps_on_the_same_grid(config, scale):
    cells = [12, 16] if config["geometry"]["kind"] == "heap" else 100
    config = {**config, "solver": {"cells": cells, "rtol": 1e-10, "continuation": HALF_DECADES,
                                   "max_iterations": 400}}
    estimate, true = same_grid_truth(config, scale)
    assert true > 1e-3 and 1 / 3 < estimate / true < 3, (estimate, true)


def test_a_plugin_law_is_estimated_against_its_exact_film():
    pytest.importorskip("rheoflow_herschel_bulkley")
    result = incline({"model": "herschel_bulkley", "yield_stress": 50.0, "consistency": 1.0, "n": 0.5},
                     25.0, 1e-3)
    ratio, true = ratio_to_exact(result)
    assert true > 1e-3 and 1 / 3 < ratio < 3, (ratio, true)


def test_static_layer_is_all_creep():
    """Below arctan(mu_s) the exact answer is u = 0: everything is regularisation."""
    result = incline({"model": "mu_i"}, 20.0, 1e-6, cells=50)
    d = result.diagnostics
    assert math.isinf(d["regularization_error"]) or d["regularization_error"] > 1e3
    assert len(result.warnings) == 1 and "all regularisation creep" in result.warnings[0] or \
        "mostly regularisation creep" in result.warnings[0]


def test_unregularised_and_analytic_answers_carry_no_estimate():
    newtonian = rheoflow.run({"rheology": {"model": "newtonian"}, "solver": {"cells": 20}})
    analytic = rheoflow.run({"geometry": {"kind": "simple_shear", "wall_velocity": 0.05}})
    for result in (newtonian, analytic):
        assert "regularization_error" not in result.diagnostics and result.warnings == []


@pytest.mark.parametrize("scale, warns", [(1e-2, True), (1e-4, False)])
def test_warning_line_and_root_attribute_exactly_above_the_threshold(cli, tmp_path, scale, warns):
    """Bagnold at 25 deg: the error is ~3e-3 at eps = 1e-2 (order 2 in eps)... so 22 deg, where the
    flow is slower and eps = 1e-2 makes it 10 % wrong and 1e-4 only 1e-5."""
    out = tmp_path / "r.h5"
    code, stdout, stderr = cli("run", "-o", out, "--set", "solver.cells=50", "--set", "geometry.theta_deg=22",
                               "--set", f"rheology.regularization.scale={scale}")
    assert code == 0
    result = rheoflow.load(out)
    estimate = result.diagnostics["regularization_error"]
    assert (estimate > WARN_ABOVE) == warns, estimate
    lines = [line for line in stderr.splitlines() if "warning:" in line]
    assert len(lines) == (1 if warns else 0), stderr
    if warns:
        assert "rheology.regularization.kind: none" in lines[0] and "bercovier_engelman" in lines[0]
        assert result.warnings == [lines[0].split("warning: ", 1)[1]]
        assert "warnings" in result.attrs
    else:
        assert "warnings" not in result.attrs and result.warnings == []


def test_warnings_round_trip_as_a_list_of_strings(tmp_path):
    result = rheoflow.run({"solver": {"cells": 20}})
    result.warn("first: one")
    result.warn("second")
    result.save(tmp_path / "w.h5")
    assert rheoflow.load(tmp_path / "w.h5").warnings == ["first: one", "second"]


def test_heap_near_yield_warns_that_its_flow_is_creep():
    """20.95 deg, barely above arctan(mu_s) = 20.9 deg at the surface: the regularised Q* is creep."""
    result = rheoflow.run("configs/heap/jop2006_fig3.yaml", ["geometry.theta_deg=20.95", "solver.cells=[16, 20]"])
    d = result.diagnostics
    assert d["regularization_error"] > 1 and len(result.warnings) == 1
    assert d["creep_relative"] > 0.5 and np.isclose(d["creep_flow_rate_estimate"],
                                                    abs(d["flow_rate"] - d["regularization_error_extrapolated"]))


@pytest.mark.slow  # Picard's sweeps: about 8 s on a loaded machine
def test_picard_runs_are_estimated_too():
    """The re-solve is Newton whatever the strategy (Picard would need hundreds of sweeps for it)."""
    result = rheoflow.run({"rheology": {"regularization": {"scale": 1e-2}},
                           "geometry": {"kind": "inclined_plane", "theta_deg": 22.0},
                           "solver": {"cells": 20, "strategy": "picard", "rtol": 1e-6, "continuation": []}})
    d = result.diagnostics
    assert result.converged and d["regularization_error_iterations"] < 20
    assert 1 / 3 < d["regularization_error"] / abs(d["flow_rate"] / d["flow_rate_exact"] - 1) < 3
    assert "regularisation error" in result.summary()


@pytest.mark.parametrize("theta, scale", [(22.6, 1e-3), (22.6, 1e-4)])
def test_heap_estimate_within_factor_3_of_the_exact_solve(theta, scale):
    """Against the vanishing-regularisation limit of the same (FV) discrete problem on the same grid: eps =
    1e-10 sqrt(g/d), within ~1e-8 of it. (The exact solve, regularization.kind: none, solves the 2-D heap
    on the dual-mesh P1 problem, whose discretisation error is not the regularisation's.)"""
    base = ["solver.cells=[16, 20]", "geometry.depth=0.07526", f"geometry.theta_deg={theta}"]
    cfg = "configs/heap/jop2006_fig3.yaml"
    regularised = rheoflow.run(cfg, base + [f"rheology.regularization.scale={scale}"])
    exact = rheoflow.run(cfg, base + ["rheology.regularization.scale=1e-10", "solver.rtol=1e-10",
                                      "solver.continuation=[1e-1, 1e-3, 1e-5, 1e-7, 1e-9]"])
    assert exact.converged
    free = rheoflow.run(cfg, base + ["rheology.regularization.kind=none", "solver.continuation=null"])
    assert free.converged and "regularization_error" not in free.diagnostics and free.warnings == []
    true = abs(regularised.diagnostics["flow_rate"] / exact.diagnostics["flow_rate"] - 1)
    estimate = regularised.diagnostics["regularization_error"]
    assert true > 1e-3 and 1 / 3 < estimate / true < 3, (estimate, true)
    extrapolated = regularised.diagnostics["regularization_error_extrapolated"]
    assert abs(extrapolated / exact.diagnostics["flow_rate"] - 1) < 0.1 * true  # Q(eps = 0), ten times closer


def test_bingham_film_estimate_within_factor_3_of_the_exact_solve_on_the_same_grid():
    tau_y = 0.9 * RHO * G * math.sin(math.radians(25.0)) * 0.01
    law = {"model": "bingham", "yield_stress": tau_y, "plastic_viscosity": 1.0}
    regularised = incline(law, 25.0, 1e-4, cells=100)
    exact = rheoflow.run({"rheology": {**law, "regularization": {"kind": "none"}},
                          "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01},
                          "solver": {"cells": 100, "rtol": 1e-10}})
    assert exact.converged
    true = abs(regularised.diagnostics["flow_rate"] / exact.diagnostics["flow_rate"] - 1)
    assert true > 1e-3 and 1 / 3 < regularised.diagnostics["regularization_error"] / true < 3


@pytest.mark.parametrize("scale", [1e-5, 1e-6])
def test_the_tangent_estimate_of_large_grids_agrees_with_the_re_solve_and_the_truth(scale):
    """From TANGENT_FROM cells the estimate is one linear solve (the tangent in eps); here asked for on a
    small heap (solver.regularization_error_method: tangent) and checked against the re-solve estimate
    and against the vanishing-eps limit."""
    from rheoflow.drivers import regularization_error as estimate

    cfg = "configs/heap/jop2006_fig3.yaml"
    base = ["solver.cells=[16, 20]", "geometry.depth=0.07526", f"rheology.regularization.scale={scale}"]
    resolved = rheoflow.run(cfg, base)
    tangent = rheoflow.run(cfg, base + ["solver.regularization_error_method=tangent"])
    assert rheoflow.run(cfg, base + ["solver.regularization_error_method=resolve"]).diagnostics[
        "regularization_error"] == resolved.diagnostics["regularization_error"]  # auto below TANGENT_FROM
    assert tangent.diagnostics["regularization_error_method"] == estimate.TANGENT_METHOD
    assert resolved.diagnostics["regularization_error_method"] == estimate.METHOD
    assert tangent.diagnostics["regularization_error_linear_solves"] == 1
    ratio = tangent.diagnostics["regularization_error"] / resolved.diagnostics["regularization_error"]
    assert 0.8 < ratio < 1.25, ratio
    limit = rheoflow.run(cfg, ["solver.cells=[16, 20]", "geometry.depth=0.07526", "rheology.regularization.scale=1e-10",
                               "solver.rtol=1e-10", "solver.continuation=[1e-1, 1e-3, 1e-5, 1e-7, 1e-9]"])
    true = abs(tangent.diagnostics["flow_rate"] / limit.diagnostics["flow_rate"] - 1)
    assert 1 / 3 < tangent.diagnostics["regularization_error"] / true < 3


def test_a_tangent_estimate_above_the_warning_threshold_is_replaced_by_the_re_solves():
    from rheoflow.drivers import regularization_error as estimate

    r = incline({"model": "mu_i"}, 20.91, 1e-4, regularization_error_method="tangent")  # mostly creep: the tangent is not trusted there
    assert r.diagnostics["regularization_error"] > estimate.WARN_ABOVE
    assert r.diagnostics["regularization_error_method"] == estimate.METHOD
