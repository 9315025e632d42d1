"""Nonlinear elimination of the residual's support (rheoflow.solvers.elimination): the patch's residual
is the grid's, the selection finds local residuals only, and the answer is unchanged."""
import numpy as np
import pytest

import rheoflow
from rheoflow.solvers import elimination
from rheoflow.solvers.elimination import LocalElimination, Patch
from rheoflow.solvers.newton import PrimalDual


def _heap(cells, **solver):
    # on FV, the discretisation elimination is built on (auto would take P1 without it below 40,000 cells)
    return {"geometry": {"kind": "heap", "depth": 0.02}, "solver": {"cells": cells, "discretization": "fv", **solver}}


def _system(cells):
    from rheoflow.config import load_config
    from rheoflow.solvers.system import System

    cfg = load_config(_heap(cells))
    law = cfg.build_rheology()
    problem = cfg.geometry.cls(cfg.geometry.params, cfg.material).problem(law, cfg.cells())
    return System(problem), law


def test_the_patch_residual_is_the_grids_on_its_rows_after_any_change_on_the_selected_cells():
    system, law = _system([128, 96])
    d = system.momentum
    rng = np.random.default_rng(3)
    u = rng.uniform(0.0, 1e-2, d.n_cells)
    pd = PrimalDual(d)
    R, _ = pd.residual_and_jacobian(u, law)
    local = LocalElimination(system, pd)
    R_peaked = np.zeros_like(R)
    R_peaked[[40, 41, 200]] = [1.0, -2.0, 0.5]  # a residual on three cells
    S = local.select(R_peaked)
    assert S is not None and {40, 41, 200} <= set(S) and len(S) < d.n_cells
    in_S = np.zeros(d.n_cells, bool)
    in_S[S] = True
    rows = np.flatnonzero(local._rows_of(local._faces_reading(in_S)))
    face_mask = local.bounds.T @ np.isin(np.arange(d.n_cells), rows)
    faces = np.flatnonzero(face_mask)
    cols = np.union1d(np.flatnonzero(local.gradient.T @ np.tile(face_mask, d.dim)), S)
    patch = Patch(d, faces, rows, cols)
    v = u.copy()
    v[S] += rng.normal(0.0, 1e-3, len(S))  # any change on S
    R_grid, _ = PrimalDual(d).residual_and_jacobian(v, law)
    R_patch, J_patch = PrimalDual(patch).residual_and_jacobian(v[cols], law)
    assert np.allclose(R_patch, R_grid[rows], rtol=1e-12, atol=1e-12 * np.abs(R_grid).max())
    outside = np.setdiff1d(np.arange(d.n_cells), rows)
    R_before, _ = PrimalDual(d).residual_and_jacobian(u, law)
    assert np.array_equal(R_grid[outside], R_before[outside])  # no other row changed
    _, J_grid = PrimalDual(d).residual_and_jacobian(v, law)
    assert np.allclose(J_patch.toarray()[:, np.searchsorted(cols, S)], J_grid[rows][:, S].toarray())


def test_a_residual_spread_over_the_grid_is_not_eliminated():
    system, _ = _system([32, 24])
    local = LocalElimination(system, PrimalDual(system.momentum))
    assert local.select(np.ones(system.n_cells)) is None  # 99 % of it needs nearly every cell
    assert local.select(np.zeros(system.n_cells)) is None


def test_auto_eliminates_only_large_cartesian_primal_dual_systems_and_true_says_why_it_cannot():
    system, _ = _system([32, 24])
    pd = PrimalDual(system.momentum)
    assert system.n_cells < elimination.FROM
    assert not LocalElimination.applies(system, pd)  # auto: too small to pay
    assert LocalElimination.applies(system, pd, True)  # asked for: it runs
    assert not LocalElimination.applies(system, pd, False)
    assert not LocalElimination.applies(system, None, True)  # the primal Jacobian: no dual variable to move
    from rheoflow.errors import ConfigError
    from rheoflow.solvers.newton import Newton

    with pytest.raises(ConfigError, match=r"solver.elimination: true cannot run here: .*primal_dual"):
        Newton(system, linearization=None).eliminate(True)


def test_elimination_keeps_the_answer_and_saves_global_newton_steps():
    config = _heap([128, 128], sequencing=True, regularization_error=False, rtol=1e-10)
    plain = rheoflow.run({**config, "solver": {**config["solver"], "elimination": False}})
    eliminated = rheoflow.run({**config, "solver": {**config["solver"], "elimination": True}})
    assert plain.converged and eliminated.converged
    assert plain.attrs["nonlinear_elimination"] == "off"
    assert eliminated.attrs["nonlinear_elimination"].split()[0].isdigit()
    finest = lambda r: int(r.attrs["sequencing"].split(", ")[-1].split(": ")[1].split()[0])  # noqa: E731
    assert finest(eliminated) < finest(plain)
    assert "local)" in eliminated.attrs["sequencing"].split(", ")[-1]
    assert eliminated.diagnostics["Q_star"] == pytest.approx(plain.diagnostics["Q_star"], rel=1e-8)
    assert np.max(np.abs(eliminated.u - plain.u)) <= 1e-7 * np.max(np.abs(plain.u))
