"""Grid sequencing: coarse grids, interpolation, and the same answer as the direct continuation."""
import numpy as np
import pytest

import rheoflow
from rheoflow.problem import Axis
from rheoflow.solvers.sequencing import coarsen, hierarchy, interpolate


def test_coarsening_keeps_every_other_face_and_the_extent():
    a = Axis("z", np.array([0.0, 0.1, 0.3, 0.6, 1.0, 1.5, 2.1]))  # graded, 6 cells
    assert np.array_equal(coarsen(a).faces, [0.0, 0.3, 1.0, 2.1])
    odd = Axis("y", np.linspace(0, 1, 6))  # 5 cells: the last coarse cell is wider
    assert np.allclose(coarsen(odd).faces, [0.0, 0.4, 0.8, 1.0])


def _heap(cells, **solver):
    return {"geometry": {"kind": "heap", "depth": 0.02}, "solver": {"cells": cells, **solver}}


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
    from rheoflow.solvers.fipy_steady import SEQUENCING_FROM, sequencing_pays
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
    from rheoflow.solvers import fipy_steady

    built = []
    build = fipy_steady.build_system
    monkeypatch.setattr(fipy_steady, "build_system", lambda problem: built.append(problem.shape) or build(problem))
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

    newton = Newton(type("S", (), {"residual_and_jacobian": None})(), Linear())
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
