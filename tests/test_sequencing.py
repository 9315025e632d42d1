"""Grid sequencing: coarse grids, interpolation, and the same answer as the direct continuation."""
import numpy as np
import pytest

import rheoflow
from rheoflow.problem import Axis
from rheoflow.solvers.sequencing import coarsen, face_families, hierarchy, interpolate, interpolate_faces


def test_coarsening_keeps_every_other_face_and_the_extent():
    a = Axis("z", np.array([0.0, 0.1, 0.3, 0.6, 1.0, 1.5, 2.1]))  # graded, 6 cells
    assert np.array_equal(coarsen(a).faces, [0.0, 0.3, 1.0, 2.1])
    odd = Axis("y", np.linspace(0, 1, 6))  # 5 cells: the last coarse cell is wider
    assert np.allclose(coarsen(odd).faces, [0.0, 0.4, 0.8, 1.0])


def _heap(cells, **solver):  # FV: grid sequencing is built on its faces (auto would take P1 here)
    return {"geometry": {"kind": "heap", "depth": 0.02}, "solver": {"cells": cells, "discretization": "fv", **solver}}


def test_the_hierarchy_stops_at_the_coarsest_size():
    from rheoflow.config import load_config

    cfg = load_config(_heap([64, 40]))
    law = cfg.build_rheology()
    problem = cfg.geometry.cls(cfg.geometry.params, cfg.material).problem(law, cfg.cells())
    shapes = [p.shape for p in hierarchy(problem, coarsest=8, max_grids=8)]
    assert shapes == [(32, 40), (16, 20), (8, 10)]
    linear = {"y": 3.0, "z": -2.0}
    fine, coarse = hierarchy(problem, 8, 2)
    cy, cz = np.meshgrid(coarse.axes[0].centres, coarse.axes[1].centres)  # FiPy order: y fastest
    q = (1 + linear["y"] * cy + linear["z"] * cz).ravel()
    fy, fz = np.meshgrid(fine.axes[0].centres, fine.axes[1].centres)
    inside = ((fy >= cy.min()) & (fy <= cy.max()) & (fz >= cz.min()) & (fz <= cz.max())).ravel()
    up = interpolate(q, coarse, fine, 1)
    assert np.allclose(up[inside], (1 + linear["y"] * fy + linear["z"] * fz).ravel()[inside])  # exact for linear


def _heap_problems(cells, coarsest=8):
    from rheoflow.config import load_config

    cfg = load_config(_heap(cells))
    problem = cfg.geometry.cls(cfg.geometry.params, cfg.material).problem(cfg.build_rheology(), cfg.cells())
    return hierarchy(problem, coarsest, 2)


def test_face_fields_are_interpolated_family_by_family_exactly_for_linear_fields():
    from rheoflow.solvers.operators import Discretization

    fine, coarse = _heap_problems([64, 40])
    xf_fine, xf_coarse = (np.asarray(Discretization.build(p).mesh.faceCenters.value) for p in (fine, coarse))
    for p, xf in ((fine, xf_fine), (coarse, xf_coarse)):  # the families are FiPy's face order
        points = np.concatenate([np.stack([g.ravel() for g in np.meshgrid(*f)]) for f in face_families(p)], axis=1)
        assert np.allclose(points, xf)
    field = lambda x: np.stack([1 + 3 * x[0] - 2 * x[1], -x[0] + 5 * x[1]])  # noqa: E731
    up = interpolate_faces(field(xf_coarse), coarse, fine)
    # within each family, between its outermost coarse points: exact; beyond them: held constant
    inside = np.concatenate([np.logical_and(*[(g >= a.min()) & (g <= a.max()) for g, a in
                                              zip(np.meshgrid(*f), c)]).ravel()
                             for f, c in zip(face_families(fine), face_families(coarse))])
    assert 0 < inside.sum() < len(inside)
    assert np.allclose(up[:, inside], field(xf_fine)[:, inside])
    cy, (fy, fz), top = coarse.axes[0].centres, xf_fine, xf_coarse[1].max()
    beyond = (fy < cy.min()) & np.isclose(fz, top)  # faces on the top row nearer the wall than any coarse centre
    assert beyond.any() and np.allclose(up[:, beyond], field(np.array([[cy.min()], [top]])))


def _alphas(monkeypatch, **solver):
    """The line search's step of every Newton step on the finest grid of a sequenced heap run."""
    from rheoflow.solvers import newton

    steps, accept = [], newton.Newton._accept
    monkeypatch.setattr(newton.Newton, "_accept", lambda self, trial, dx, alpha, law, solves: steps.append(
        (self.system.n_cells, alpha)) or accept(self, trial, dx, alpha, law, solves))
    result = rheoflow.run(_heap([128, 128], sequencing=True, regularization_error=False, **solver))
    finest = max(n for n, _ in steps)
    return result, [a for n, a in steps if n == finest]


def test_the_dual_variable_carried_between_grids_spares_the_damped_steps(monkeypatch):
    carried, alphas = _alphas(monkeypatch)
    from rheoflow.solvers import newton

    monkeypatch.setattr(newton.PrimalDual, "carry", lambda self, *args: False)  # start from the velocity alone
    fresh, damped = _alphas(monkeypatch)
    assert carried.converged and fresh.converged
    # from the velocity alone the line search cuts the first steps to 1/8; with the carried stress to 1/2 at most
    assert min(alphas) >= 0.5 > min(damped)
    assert sum(a < 1 for a in alphas) < sum(a < 1 for a in damped)
    assert carried.diagnostics["Q_star"] == pytest.approx(fresh.diagnostics["Q_star"], rel=1e-8)


def test_sequenced_and_direct_solves_agree_and_the_choice_is_recorded():
    direct = rheoflow.run(_heap([48, 48], sequencing=False, rtol=1e-10))
    sequenced = rheoflow.run(_heap([48, 48], sequencing=True, sequencing_coarsest=6, rtol=1e-10))
    assert direct.converged and sequenced.converged
    assert direct.attrs["sequencing"] == "off"
    grids = sequenced.attrs["sequencing"]
    assert grids.startswith("6x6:") and grids.split(", ")[-1].startswith("24x48:")
    assert sequenced.diagnostics["Q_star"] == pytest.approx(direct.diagnostics["Q_star"], rel=1e-8)
    assert np.max(np.abs(sequenced.u - direct.u)) <= 1e-7 * np.max(np.abs(direct.u))
    small = rheoflow.run(_heap([16, 16]))  # auto: below the size where sequencing pays
    assert small.attrs["sequencing"] == "off" and small.attrs["linear_solver"].startswith("auto: ")


def test_auto_sequencing_only_where_it_was_measured_to_pay():
    from rheoflow.config import load_config
    from rheoflow.solvers.routes import SEQUENCING_FROM, sequencing_pays
    from rheoflow.solvers.system import System

    n = 2 * int(SEQUENCING_FROM**0.5)  # even (the heap's full width), and 4x the threshold

    def problem_of(config):
        cfg = load_config(config)
        geometry = cfg.geometry.cls(cfg.geometry.params, cfg.material)
        return geometry.problem(cfg.build_rheology(), (n, n))

    heap = problem_of({"geometry": {"kind": "heap", "depth": 0.05}})
    split = problem_of({"geometry": {"kind": "split_bottom"}})
    ngf = problem_of({"geometry": {"kind": "heap", "depth": 0.05}, "rheology": {"model": "nonlocal_fluidity"}})
    assert sequencing_pays(heap, System(heap))
    assert not sequencing_pays(split, System(split))  # cylindrical: sequenced, 240 x 96 stalls
    assert not sequencing_pays(ngf, System(ngf))  # coupled fields


def test_the_estimate_re_solves_on_the_system_of_the_solve(monkeypatch):
    from rheoflow.solvers import build as building, fipy_steady

    built = []
    build = building.build_system
    monkeypatch.setattr(building, "build_system", lambda problem: built.append(problem.shape) or build(problem))
    reused = rheoflow.run(_heap([16, 16], sequencing=False))
    assert reused.diagnostics["regularization_error_levels"] >= 1
    assert built == [(8, 16)]  # one build: the re-solves at eps/10, ... use the solve's own system
    monkeypatch.setattr(fipy_steady.FipySteady, "_reused", lambda self, problem: None)
    fresh = rheoflow.run(_heap([16, 16], sequencing=False))
    assert len(built) == 1 + 1 + fresh.diagnostics["regularization_error_levels"]
    assert reused.diagnostics["regularization_error"] == pytest.approx(fresh.diagnostics["regularization_error"],
                                                                        rel=1e-6)


def test_eisenstat_walker_forcing_terms():
    from rheoflow.solvers.newton import Newton

    class Linear:  # accepts a forcing term, like cholmod_gmres
        def takes_forcing(self, J):
            return True

    newton = Newton(type("S", (), {"residual_and_jacobian": None, "variational": False, "coupled": False})(), Linear())
    newton.recent, newton.eta, newton.alpha = [1.0], None, 0.0
    assert newton.forcing() == 0.0  # the first step of a level: exact
    newton.alpha = 1.0
    assert newton.forcing() == Newton.ETA_MAX  # no ratio yet
    newton.recent += [0.3]  # slow, linear convergence: loose
    assert newton.forcing() == min(Newton.ETA_MAX, Newton.GAMMA * 0.09)
    newton.recent += [0.3 * 0.01]  # quadratic: tight
    assert newton.forcing() == pytest.approx(Newton.GAMMA * 1e-4)
    newton.alpha = 0.5  # after a damped step: exact again
    assert newton.forcing() == 0.0
    newton.carried, newton.recent, newton.alpha = True, [1.0], 0.0  # a carried start: its first step tight
    assert newton.forcing() == Newton.CARRIED_FORCING
    newton.recent, newton.alpha = [1.0, 0.5], 0.5  # a later cut step: exact
    assert newton.forcing() == 0.0
    newton.alpha, newton.eta, newton.recent = 1.0, 1e-3, [1e-3, 1e-6]  # quadratic: 0.9e-6 by the rule ...
    newton.goal = 1e-8
    assert newton.forcing() == pytest.approx(0.5 * 1e-8 / 1e-6)  # ... but half the way to the goal is enough
