"""The exact yield-stress solve (regularization.kind: none; docs/numerics.md, "Exact yield stress"):
rigid zones with strain rate exactly zero, the exact profiles of physics.md 5a at second order,
static or flowing either side of the critical yield stress, Bagnold near yield (physics.md section 8),
and one-line refusals."""
import math

import numpy as np
import pytest

import rheoflow

G, RHO, THETA, H = 9.81, 0.6 * 2500.0, math.radians(25.0), 0.01
F = RHO * G * math.sin(THETA)  # driving force per volume [N/m^3]
ETA_P = 1.0
MU_S, MU_2, I0, D = math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279, 0.53e-3
EXACT = {"kind": "none"}


def film(z, tau_y):
    """Bingham film (physics.md 5a): parabola below h0 = h - tau_y/f, rigid plug above."""
    h0 = H - tau_y / F
    zc = np.minimum(z, h0)
    return F / (2 * ETA_P) * (2 * h0 * zc - zc**2)


def bingham(cells, tau_y, **solver):
    return rheoflow.run({
        "rheology": {"model": "bingham", "yield_stress": tau_y, "plastic_viscosity": ETA_P,
                     "regularization": EXACT},
        "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": H},
        "solver": {"cells": cells, **solver}})


def bagnold(theta_deg, z):
    t = math.tan(math.radians(theta_deg))
    i_theta = I0 * (t - MU_S) / (MU_2 - t)
    return (2 / 3) * (i_theta / D) * math.sqrt(0.6 * G * math.cos(math.radians(theta_deg))) * (H**1.5 - (H - z) ** 1.5)


def test_bingham_plug_is_exactly_rigid_and_the_yield_surface_sits_within_a_cell():
    tau_y = 20.0
    result = bingham(200, tau_y)
    assert result.converged and result.attrs["regularization_kind"] == "none"
    rate, yielded, z = result.fields["shear_rate"], result.fields["yielded"].astype(bool), result.mesh["z"]
    h0 = H - tau_y / F
    plug = z > h0 + H / 200
    assert np.all(rate[plug] == 0.0)  # exactly zero, not small
    assert not yielded[plug].any() and yielded[z < h0 - H / 200].all()
    assert np.ptp(result.u[plug]) < 1e-12 * result.u.max()  # the plug moves as one
    assert np.all(np.isinf(result.fields["viscosity"][plug]))
    first_rigid = np.argmin(yielded)
    assert abs((200 - first_rigid) * H / 200 - tau_y / F) <= H / 200
    assert result.attrs["yielded_criterion"].startswith("strain-rate support")


def test_regularised_results_say_how_yielded_was_obtained():
    result = rheoflow.run({"rheology": {"model": "bingham", "yield_stress": 20.0},
                           "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": H},
                           "solver": {"cells": 50}})
    assert result.attrs["yielded_criterion"] == "stress criterion |tau| > tau_y(P)"


def test_bingham_film_converges_at_second_order_without_regularisation_error():
    grids, errors = (20, 40, 80, 160), []
    for cells in grids:
        result = bingham(cells, 20.0)
        assert result.converged
        exact = film(result.mesh["z"], 20.0)
        errors.append(np.linalg.norm(result.u - exact) / np.linalg.norm(exact))
    order = -np.polyfit(np.log(grids), np.log(errors), 1)[0]
    assert order > 1.8 and errors[-1] < 1e-4, (errors, order)


@pytest.mark.parametrize("ratio, flows", [(1.0005, False), (0.9995, True)])
def test_bingham_film_either_side_of_its_critical_yield_stress(ratio, flows):
    critical = F * H  # the base stress: a film is static once tau_y >= f h
    result = bingham(100, ratio * critical)
    assert result.converged
    if flows:
        # only the bottom 0.05 % of the depth flows, inside the first cell: it yields, the rest is a plug
        assert result.u.max() > 0 and result.fields["yielded"][0] == 1
        assert not result.fields["yielded"][1:].any() and np.all(result.fields["shear_rate"][1:] == 0.0)
    else:
        assert np.all(result.u == 0.0) and np.all(result.fields["shear_rate"] == 0.0)
        assert not result.fields["yielded"].any()


def test_incline_just_above_yield_reproduces_bagnold_to_the_grid():
    # 20.91 deg, 0.01 deg above arctan(mu_s): the regularised answer is mostly creep there (issue 10)
    result = rheoflow.run({"rheology": {"regularization": EXACT},
                           "geometry": {"theta_deg": 20.91, "depth": H}, "solver": {"cells": 200}})
    assert result.converged
    exact = bagnold(20.91, result.mesh["z"])
    assert np.linalg.norm(result.u - exact) / np.linalg.norm(exact) < 1e-4


def test_incline_below_yield_is_exactly_static():
    result = rheoflow.run({"rheology": {"regularization": EXACT},
                           "geometry": {"theta_deg": 20.8, "depth": H}, "solver": {"cells": 100}})
    assert result.converged
    assert np.all(result.u == 0.0) and np.all(result.fields["shear_rate"] == 0.0)


def test_law_without_a_yield_stress_split_is_refused_in_one_line(cli, tmp_path):
    out = tmp_path / "r.h5"
    code, _, err = cli("run", "--set", "rheology.model=mu_i_regularized",
                       "--set", "rheology.regularization.kind=none", "-o", out)
    assert code == 2 and not out.exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "mu_i_regularized" in lines[0] and "kind: none" in lines[0]
    assert "Traceback" not in err


def test_picard_has_no_exact_solve(cli, tmp_path):
    code, _, err = cli("run", "--set", "rheology.regularization.kind=none", "--set", "solver.strategy=picard",
                       "-o", tmp_path / "r.h5")
    assert code == 2 and "picard" in err and len(err.strip().splitlines()) == 1


def test_an_exact_solve_that_cannot_converge_says_so(cli, tmp_path):
    out = tmp_path / "r.h5"
    code, _, err = cli("run", "--set", "rheology.model=bingham", "--set", "rheology.yield_stress=20",
                       "--set", "rheology.regularization.kind=none", "--set", "solver.max_iterations=1",
                       "-o", out)
    assert code == 4 and "no convergence" in err
    assert rheoflow.load(out).converged is False


def test_transient_refuses_the_exact_solve_where_it_has_none_in_one_line(cli, tmp_path):
    """The transient's exact route (tests/test_transient_exact.py) marches 1-D scenes: a 2-D heap is refused."""
    code, _, err = cli("run", "--set", "solver.backend=fipy_transient", "--set", "geometry.kind=heap",
                       "--set", "geometry.depth=0.016", "--set", "rheology.regularization.kind=none",
                       "-o", tmp_path / "t.h5")
    assert code == 2 and "transient" in err and "1-D scenes only" in err and len(err.strip().splitlines()) == 1


def test_simple_shear_with_gravity_has_an_exactly_rigid_layer_under_the_shear_band():
    from pathlib import Path

    config = Path(__file__).resolve().parents[1] / "configs" / "simple_shear" / "gravity_localisation.yaml"
    result = rheoflow.run(config, ["rheology.regularization.kind=none", "solver.cells=100"])
    assert result.converged
    yielded = result.fields["yielded"].astype(bool)
    assert yielded[-1] and not yielded[0]  # sheared under the moving plate, rigid at the base
    first = np.argmax(yielded)
    assert not yielded[:first].any() and yielded[first:].all()  # one yield surface
    assert np.all(result.fields["shear_rate"][:first] == 0.0)  # exactly
    assert np.all(np.abs(result.u[:first]) < 1e-11 * result.u.max())  # at rest to the solve's round-off
    assert result.diagnostics["l2_error"] < 5e-3  # the exact profile of physics.md 5c, to the grid


def test_flowing_thickness_from_the_strain_rate_support():
    from rheoflow.geometry.heap_diagnostics import flowing_thickness_from_support
    from rheoflow.problem import Axis

    z = Axis.uniform("z", 1.0, 4)
    yielded = np.array([[0, 0, 1, 1],    # yields in the top two cells: h = 0.5
                        [0, 0, 0, 0],    # rigid: h = 0
                        [1, 0, 1, 1],    # a yielded cell under a rigid one does not count: h = 0.5
                        [1, 1, 1, 1]])   # yields to the base: h = 1
    assert np.allclose(flowing_thickness_from_support(yielded, z), [0.5, 0.0, 0.5, 1.0])


def test_heap_diagnostics_say_how_the_flowing_thickness_was_obtained():
    r = rheoflow.run({"geometry": {"kind": "heap", "depth": 0.04}, "solver": {"cells": [8, 12]}})
    assert r.diagnostics["flowing_thickness_criterion"].startswith("stress criterion")


HEAP = "configs/heap/jop2006_fig3.yaml"


def heap_exact(cells, *sets):
    from pathlib import Path

    config = Path(__file__).resolve().parents[1] / HEAP
    return rheoflow.run(config, ["rheology.regularization.kind=none", "solver.continuation=null",
                                 "solver.discretization=p1_dual", f"solver.cells={list(cells)}", *sets])


def test_heap_just_above_the_yield_angle_is_exactly_static():
    # 20.95 deg: regularised (eps 1e-6) the heap 'flows' at Q* ~ 1e-2, all of it creep (issue 10)
    r = heap_exact((18, 20), "geometry.theta_deg=20.95")
    assert r.converged and r.diagnostics["static"]
    assert np.all(r.u == 0.0) and np.all(r.fields["shear_rate"] == 0.0) and r.diagnostics["Q_star"] == 0.0


def test_flowing_heap_is_solved_exactly_with_compact_rigid_zones():
    # the dual-mesh P1 problem is a convex minimisation: its multipliers converge on a flowing heap
    exact = heap_exact((36, 40))
    assert exact.converged and exact.attrs["exact_method"] == "multipliers"
    rate, yielded = exact.fields["shear_rate"], exact.fields["yielded"].astype(bool)
    assert yielded.any() and (~yielded).any()
    assert np.all(rate[~yielded] == 0.0) and np.all(np.isinf(exact.fields["viscosity"][~yielded]))
    assert np.all(exact.u[~yielded] == 0.0)  # the static zone on the walls is at rest exactly
    for column in yielded:  # compact: per column one yielded layer from the free surface down
        k = np.flatnonzero(column)
        assert len(k) == 0 or (k[-1] == len(column) - 1 and np.all(np.diff(k) == 1))
    from pathlib import Path

    reg = rheoflow.run(Path(__file__).resolve().parents[1] / HEAP, ["solver.cells=[36, 40]"])
    dz = exact.diagnostics["domain_depth"] / 40
    # the regularised stress criterion (eps 1e-6) reads the yield surface 2-3 cells deeper (its tail;
    # docs/heap.md): the two agree to that, and the difference halves per refinement (measured there)
    gap = reg.diagnostics["flowing_thickness_max"] - exact.diagnostics["flowing_thickness_max"]
    assert 0 <= gap <= 3 * dz


def test_heap_exact_q_star_converges_at_second_order_and_h_to_the_cell():
    runs = [heap_exact(cells) for cells in ((18, 20), (36, 40), (72, 80))]
    assert all(r.attrs["exact_method"] == "multipliers" for r in runs)
    q = [r.diagnostics["Q_star"] for r in runs]
    d1, d2 = q[0] - q[1], q[1] - q[2]
    assert d1 > d2 > 0
    order = math.log2(d1 / d2)
    assert order > 1.8, (q, order)  # measured 2.8 (docs/heap.md): the FV scheme's is 0.75-1
    # against the grid-converged Q* = 19.02 +- 0.01 of the FV scheme (docs/heap.md, "Grid convergence of
    # Q*"), the paper grid is 0.2 % off, the FV scheme's 3.4 %
    assert abs(q[2] / 19.02 - 1) < 0.005
    h = [r.diagnostics["h_over_W"] for r in runs]
    for n, (coarse, fine) in zip((20, 40), zip(h, h[1:])):  # the support is exact to the cell
        assert abs(coarse - fine) <= 1.0 / n + 1e-12, h


@pytest.mark.parametrize("model", ["drucker_prager", "herschel_bulkley"])
def test_every_yield_stress_law_solves_exactly_on_the_incline(model):
    if model == "herschel_bulkley":
        pytest.importorskip("rheoflow_herschel_bulkley")
    result = rheoflow.run({"rheology": {"model": model, "regularization": EXACT},
                           "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": H},
                           "solver": {"cells": 100}})
    assert result.converged and result.attrs["exact_method"] == "multipliers"
    assert result.diagnostics["l2_error"] < 3e-4  # the closed-form profile of physics.md 5a, to the grid
    rigid = ~result.fields["yielded"].astype(bool)
    assert np.all(result.fields["shear_rate"][rigid] == 0.0)


@pytest.mark.parametrize("model", ["bingham", "herschel_bulkley"])
def test_an_exact_answer_without_a_rigid_element_is_an_answer_not_a_crash(model):
    """Issue 20's robustness matrix and issue 25's fuzz: where every face yields (the default Bingham and
    Herschel-Bulkley laws on the heap at 22.6 deg, on the FV exact route), the rigid-zone snapping has
    nothing to snap ('cannot reshape array of size 0' was an internal error, exit 1)."""
    if model == "herschel_bulkley":
        pytest.importorskip("rheoflow_herschel_bulkley")
    r = heap_exact_fv(model)
    assert r.converged and r.attrs["exact_method"] == "multipliers" and r.fields["yielded"].all()
    assert np.all(np.isfinite(r.u)) and r.diagnostics["Q_star"] > 0


def heap_exact_fv(model):
    from pathlib import Path

    return rheoflow.run(Path(__file__).resolve().parents[1] / HEAP, [
        f"rheology={{model: {model}, regularization: {{kind: none}}}}", "solver.continuation=null",
        "solver.rtol=1e-10", "geometry.depth=0.07526", "solver.cells=[36, 40]"])


def test_path_error_near_yield_is_relative_to_the_flow_not_to_the_first_levels_creep():
    from rheoflow.solvers.exact import path_error

    # a flowing limit 1e4 times slower than the first level's creep: the estimate is relative to the flow
    assert path_error(1e-8, 1e-6, 1e-4, 1e-4, 1.0) == pytest.approx(1e-8 * 0.01 / 0.99 / 1e-4)
    # a limit at rest (the velocity falls with eps): relative to the largest velocity met
    assert path_error(1e-8, 1e-6, 1e-8, 1e-6, 1.0) == pytest.approx(1e-8 * 0.01 / 0.99)
    # changes that fall more slowly than O(eps) weigh more; changes that do not fall have no estimate
    assert path_error(1e-8, 1e-7, 1e-4, 1e-4, 1.0) == pytest.approx(1e-8 * 0.1 / 0.9 / 1e-4)
    assert path_error(1e-7, 1e-7, 1e-4, 1e-4, 1.0) == math.inf


def test_fv_exact_heap_near_yield_agrees_across_tolerances():
    # 21.0 deg, Q* ~ 1.4e-3: the estimate relative to the largest |u| met (the creep at eps = 0.1 sqrt(g/d),
    # 6e4 times the flow) passed path following at rtol 1e-8 that was 6e-5 off in Q*
    from pathlib import Path

    def q(rtol):
        r = rheoflow.run(Path(__file__).resolve().parents[1] / HEAP, [
            "rheology={model: drucker_prager, regularization: {kind: none}}", "solver.continuation=null",
            "geometry.theta_deg=21.0", "geometry.depth=0.07526", f"solver.rtol={rtol}"])
        assert r.converged
        return r.diagnostics["Q_star"]

    assert q(1e-8) == pytest.approx(q(1e-12), rel=1e-5)


def test_p1_exact_herschel_bulkley_heap_is_the_vanishing_regularisation_limit():
    """A power-law rate part singular at rest (n = 0.5): the dual mesh's way-points must still move u.
    At level_rtol alone every way-point started beneath it, and the updates stopped at a compatibility
    defect of 4e-13 beside a u-equation at relative residual 4e-2: Q* 0.24 % off its eps -> 0 limit
    (issue 20's robustness matrix, check 3)."""
    pytest.importorskip("rheoflow_herschel_bulkley")
    from pathlib import Path

    sets = ["geometry.depth=0.07526", "solver.cells=[36, 40]", "solver.rtol=1e-10",
            "solver.discretization=p1_dual"]
    law = "rheology={model: herschel_bulkley, regularization: %s}"
    config = Path(__file__).resolve().parents[1] / HEAP
    exact = rheoflow.run(config, [law % "{kind: none}", "solver.continuation=null", *sets])
    limit = rheoflow.run(config, [law % "{kind: bercovier_engelman, scale: 1e-9}",
                                  "solver.continuation=[1.0e-2, 1.0e-4, 1.0e-6, 1.0e-8]", *sets])
    assert exact.converged and limit.converged and exact.attrs["exact_method"] == "multipliers"
    q, q_limit = exact.diagnostics["Q_star"], limit.diagnostics["Q_star"]
    assert abs(q / q_limit - 1) < 1e-6, (q, q_limit)
