"""The cell shear rate beside a free surface or a traction face (docs/numerics.md, "The cell shear rate
at a free surface or traction face"): the incline's top cell against the Bagnold closed form, the
stress-driven annulus's inner cell against its quadrature, the heap's top row against a finer grid, the
ill-posed flags there, and every other cell's rate left as it was (the Green-Gauss one, bit for bit).

The closed forms are written here, independently of the geometries' own quadratures. Before this
reconstruction the Green-Gauss gradient gave 0.707 of the exact rate in the incline's top cell on every
grid, 0.36-0.50 in the annulus's inner cell and 0.62-0.65 in the heap's top row."""
import math

import numpy as np
import pytest

import rheoflow
from rheoflow.config import load_config
from rheoflow.schema import G
from rheoflow.solvers.operators import Discretization

MU_S, MU_2, I0 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279
D, RHO_S, PHI, H = 0.53e-3, 2500.0, 0.6, 0.01
RI, RO, P_ANNULUS = 0.02, 0.04, 100.0
W = 0.07526


def incline(theta, cells, **sections):
    config = {"geometry": {"theta_deg": theta, "depth": H}, "solver": {"cells": cells}}
    for key, value in sections.items():
        config.setdefault(key, {}).update(value)
    return rheoflow.run(config)


def bagnold_inertial_number(theta):
    t = math.tan(math.radians(theta))
    return I0 * (t - MU_S) / (MU_2 - t)


def bagnold_rate(theta, z):
    """|gd| = I_theta sqrt(P/rho_s)/d with P = phi rho_s g cos(theta) (H - z)."""
    return bagnold_inertial_number(theta) / D * np.sqrt(PHI * G * math.cos(math.radians(theta)) * (H - z))


@pytest.mark.parametrize("regularization", [{"scale": 1e-9}, {"kind": "none"}])
def test_incline_top_cell_is_the_bagnold_rate_on_every_grid(regularization):
    # the incline's stress is linear in depth, so the reconstruction is exact: what is left is the
    # solve's tolerance and the regularisation, not a factor (Green-Gauss: 0.7071 on every grid)
    for n in (20, 80, 320):
        r = incline(25.0, n, rheology={"regularization": regularization})
        assert r.converged
        exact = bagnold_rate(25.0, r.mesh["z"])
        assert r.fields["shear_rate"][-1] == pytest.approx(exact[-1], rel=1e-7), n
        assert r.fields["inertial_number"][-1] == pytest.approx(bagnold_inertial_number(25.0), rel=1e-7)
        assert r.fields["friction"][-1] == pytest.approx(math.tan(math.radians(25.0)), rel=1e-7)


def test_newtonian_incline_top_cell_is_exact():
    eta, theta = 0.5, 10.0
    f = PHI * RHO_S * G * math.sin(math.radians(theta))
    for n in (20, 80, 320):
        r = incline(theta, n, rheology={"model": "newtonian", "viscosity": eta})
        z = r.mesh["z"]
        assert r.fields["shear_rate"][-1] == pytest.approx(f / eta * (H - z[-1]), rel=1e-9), n


@pytest.mark.parametrize("theta, ill_posed", [(22.0, 0), (30.3, 1)])
def test_ill_posed_flag_of_the_incline_top_cell_is_that_of_the_bagnold_state(theta, ill_posed):
    # before: flagged ill-posed at 22 deg (I 0.0183 against 0.0258) and well-posed at 30.3 deg
    law = load_config({"geometry": {"theta_deg": theta}}).build_rheology()
    expected = int(np.asarray(law.ill_posed(np.array([bagnold_inertial_number(theta)])))[0])
    assert expected == ill_posed  # the closed form's own verdict (Barker et al. 2015)
    r = incline(theta, 80, rheology={"regularization": {"scale": 1e-9}})
    assert r.fields["inertial_number"][-1] == pytest.approx(bagnold_inertial_number(theta), rel=1e-6)
    assert r.fields["ill_posed"][-1] == ill_posed


@pytest.mark.parametrize("model, params, tau_i", [
    ("mu_i", {"regularization": {"scale": 1e-9}}, 50.0),
    ("bingham", {"yield_stress": 20.0, "plastic_viscosity": 0.5, "regularization": {"scale": 1e-9}}, 40.0),
    ("newtonian", {"viscosity": 0.7}, 30.0)])
def test_annulus_inner_cell_is_the_quadrature_rate_at_the_imposed_stress(model, params, tau_i):
    config = {"rheology": {"model": model, **params}, "geometry": {
        "kind": "annular_shear", "inner_radius": RI, "outer_radius": RO, "pressure": P_ANNULUS,
        "inner_shear_stress": tau_i}, "solver": {"rtol": 1e-11}}
    law = load_config(config).build_rheology().unregularised()
    for n in (25, 100, 400):
        config["solver"]["cells"] = n
        r = rheoflow.run(config)
        r0 = r.mesh["r"][0]
        stress = tau_i * (RI / r0) ** 2  # the torque balance: r^2 tau is uniform
        exact = float(law.shear_rate(np.array(stress), np.array(P_ANNULUS)))
        assert r.fields["shear_rate"][0] == pytest.approx(exact, rel=1e-8), n  # Green-Gauss: 0.36-0.50
        assert r.fields["shear_stress"][0] == pytest.approx(stress, rel=1e-8)


def heap(cells):
    return rheoflow.run({"geometry": {"kind": "heap", "width": W, "theta_deg": 22.6, "symmetry": True,
                                      "depth": W}, "solver": {"cells": list(cells), "rtol": 1e-10,
                                                              "discretization": "fv"}})  # FV's top row


def top_row_ratio(coarse, fine):
    """The coarse top row's inertial number over the fine grid's at the same (y, depth), the fine grid's
    interpolated linearly in depth and across, in the middle half of the channel (near the walls I grows
    without bound towards the surface, where P -> 0 and du/dy does not vanish)."""
    y, z, I = coarse.mesh["y"], coarse.mesh["z"], coarse.fields["inertial_number"]
    yf, zf, If = fine.mesh["y"], fine.mesh["z"], fine.fields["inertial_number"]
    column = np.array([np.interp(z[-1], zf, If[j]) for j in range(len(yf))])
    middle = np.abs(y - W / 2) < W / 4
    return np.median(I[middle, -1] / np.interp(y, yf, column)[middle])


def test_heap_top_row_agrees_with_a_finer_grid_and_its_error_falls():
    fine = heap((144, 160))
    ratios = [top_row_ratio(heap(cells), fine) for cells in ((36, 40), (72, 80))]
    # measured 0.911 and 0.953 (Green-Gauss: 0.633 at 36 x 40); against 576 x 640 0.893, 0.942, 0.973
    assert all(0.85 < q < 1.05 for q in ratios), ratios
    assert abs(ratios[1] - 1) < 0.7 * abs(ratios[0] - 1), ratios


def exact_heap(cells):
    # the shipped solver section: the P1 multipliers answer (at rtol 1e-10 the exact heap falls back to
    # FV path following, issue 20)
    return rheoflow.run("configs/heap/jop2006_fig3.yaml", overrides=[
        f"geometry.depth={W}", "rheology.regularization={kind: none}", "solver.continuation=null",
        "solver.discretization=p1_dual", f"solver.cells=[{cells[0]}, {cells[1]}]"])


def test_exact_heap_p1_top_row_agrees_with_a_finer_grid():
    fine = exact_heap((144, 160))
    assert fine.attrs["exact_method"] == "multipliers"
    for cells in ((36, 40), (72, 80)):
        coarse = exact_heap(cells)
        assert coarse.attrs["exact_method"] == "multipliers"
        # measured 0.986, 0.980 (the triangles' mean before: 1.361, 1.134); against P1 288 x 320
        # 0.984, 0.994 (benchmarks/boundary_shear_rate.py --exact-heap)
        assert 0.95 < top_row_ratio(coarse, fine) < 1.05, cells


def heap_problem(cells, **rheology):
    config = load_config({"geometry": {"kind": "heap", "width": W, "theta_deg": 22.6, "symmetry": True,
                                       "depth": W}, "rheology": rheology})
    scene = config.geometry.cls(config.geometry.params, config.material)
    return scene.problem(config.build_rheology(), cells)  # the solved half channel, 0 < y < W/2


def test_only_the_cells_at_a_traction_face_change_and_the_symmetry_plane_is_not_one():
    from rheoflow.solvers.results import to_fipy_order

    r = heap((36, 40))
    problem = heap_problem((36, 40))
    disc = Discretization.build(problem)
    q = to_fipy_order(np.ascontiguousarray(r.fields["u"][:18]))  # the half channel beside the wall y = 0
    reported = disc.cell_shear_rate(q)
    green_gauss = disc.green_gauss_shear_rate(q)
    top = np.zeros((18, 40), bool)
    top[:, -1] = True
    traction = np.zeros(disc.n_cells, bool)
    traction[disc.traction_cells] = True
    np.testing.assert_array_equal(traction, to_fipy_order(top))  # the free surface's row, nothing else
    np.testing.assert_array_equal(reported[~traction], green_gauss[~traction])  # bit for bit
    np.testing.assert_array_equal(reported, to_fipy_order(np.ascontiguousarray(r.fields["shear_rate"][:18])))
    assert np.all(reported[traction] > green_gauss[traction])  # the 0.7 factor is gone


def test_p1_surface_nodes_are_corrected_and_the_others_kept():
    from rheoflow.solvers.dual_mesh import DualMesh

    mesh = DualMesh(heap_problem((36, 20), regularization={"kind": "none"}))
    rng = np.random.default_rng(1)
    strain = rng.normal(size=(2, mesh.n_elements))
    rate = mesh.cell_shear_rate(None, strain, mesh._problem.rheology)
    w = mesh.incidence @ mesh.weights
    mean = (mesh.incidence @ (mesh.weights * np.linalg.norm(strain, axis=0))) / w
    top = np.zeros((18, 20), bool)
    top[:, -1] = True
    surface = top.T.ravel()  # FiPy order
    np.testing.assert_array_equal(rate[~surface], mean[~surface])
    assert np.all(np.isfinite(rate[surface])) and not np.array_equal(rate[surface], mean[surface])
