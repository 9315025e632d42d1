"""The linear solvers of the Newton systems: banded LU, AMG-GMRES and the automatic choice by size."""
from importlib.util import find_spec

import numpy as np
import pytest
import scipy.sparse as sp

import rheoflow
from rheoflow.errors import NotConvergedError
from rheoflow.solvers.linear import Auto, Banded, SuperLU


def _banded(n, lower, upper, seed=0):
    rng = np.random.default_rng(seed)
    diags = {k: rng.normal(size=n - abs(k)) for k in range(-lower, upper + 1)}
    diags[0] = diags[0] + 2 * (lower + upper + 1)  # diagonally dominant: well conditioned
    return sp.diags(list(diags.values()), list(diags), format="csc"), rng.normal(size=n)


@pytest.mark.parametrize("lower, upper", [(1, 1), (2, 3), (0, 1)])
def test_banded_lu_gives_the_sparse_lu_answer(lower, upper):
    J, b = _banded(300, lower, upper)
    x = Banded().solve(J, b)
    assert np.allclose(x, SuperLU().solve(J, b), rtol=1e-12, atol=0)
    assert np.linalg.norm(J @ x - b) < 1e-12 * np.linalg.norm(b)


def test_banded_lu_refuses_a_wide_band_in_one_line():
    J, b = _banded(100, 1, 1)
    J = (J + sp.csc_matrix(([1.0], ([0], [50])), shape=J.shape)).tocsc()
    with pytest.raises(NotConvergedError, match=r"^linear solver banded: bandwidth 50 exceeds 8"):
        Banded().solve(J, b)


def test_auto_chooses_by_the_pattern_and_names_its_choice():
    auto = Auto()
    J, b = _banded(50, 1, 1)
    auto.solve(J, b)
    assert auto.chosen.__class__ is Banded and "banded" in auto.describe()
    band, _ = _banded(2000, 40, 40)  # 2-D-like: a wide band, cheap enough for the banded LU
    assert Auto().choose(band) == "banded"
    corners = sp.csc_matrix(([1.0, 1.0], ([0, 1999], [1999, 0])), shape=(2000, 2000))
    wide = (band + corners).tocsc()  # work 2000 * 1999 * 3999 > BAND_WORK
    assert Auto().choose(wide) == "superlu"  # below CHOLMOD_FROM unknowns
    large = Auto()
    large.CHOLMOD_FROM = 1000
    assert large.choose(wide) == ("cholmod_gmres" if find_spec("cvxopt") else "superlu")
    coupled = Auto()
    coupled.CHOLMOD_FROM = 1000
    coupled.coupled = True  # a block Jacobian of several fields: the symmetric part is no preconditioner
    assert coupled.choose(wide) == "superlu"


def test_the_automatic_choice_is_recorded_and_keeps_the_answer():
    base = {"rheology": {"model": "bingham"}, "solver": {"cells": 200}}
    auto = rheoflow.run(base)
    lu = rheoflow.run({**base, "solver": {"cells": 200, "linear_solver": "superlu"}})
    assert auto.attrs["linear_solver"].startswith("auto: LAPACK banded")
    assert "splu" in lu.attrs["linear_solver"] and auto.attrs["linear_solves"] == lu.attrs["linear_solves"]
    assert auto.diagnostics["surface_velocity"] == pytest.approx(lu.diagnostics["surface_velocity"], rel=1e-10)


@pytest.mark.skipif(find_spec("pyamg") is None, reason="pyamg not installed")
def test_amg_gmres_gives_the_lu_answer_on_heap_newton_matrices(monkeypatch):
    from rheoflow.solvers.linear import AMG

    seen = []
    solve = SuperLU.solve
    monkeypatch.setattr(SuperLU, "solve", lambda self, J, rhs: seen.append((J, rhs)) or solve(self, J, rhs))
    rheoflow.run({"geometry": {"kind": "heap", "depth": 0.02}, "solver": {"cells": [40, 40], "linear_solver": "superlu"}})
    for J, rhs in (seen[0], seen[len(seen) // 2], seen[-1]):  # from the first to the last Newton step
        dx = AMG().solve(J, rhs)
        assert np.linalg.norm(dx - solve(SuperLU(), J, rhs)) < 1e-7 * np.linalg.norm(dx)


def _grid_laplacian(n, seed):
    """A nonsymmetric 9-point matrix on an n x n grid with random positive weights (a Newton matrix's pattern)."""
    rng = np.random.default_rng(seed)
    one = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
    band = sp.diags([1.0, 1.0, 1.0], [-1, 0, 1], shape=(n, n))
    pattern = (sp.kron(band, band) + sp.kron(one, sp.eye(n)) + sp.kron(sp.eye(n), one)).tocsc()
    pattern.data = rng.uniform(0.1, 1.0, pattern.nnz) * np.sign(pattern.data + 1e-300)
    return (pattern + sp.diags(np.full(n * n, 10.0))).tocsc(), rng.normal(size=n * n)


def test_superlu_keeps_the_ordering_of_a_pattern_and_its_answers():
    solver = SuperLU()
    for seed in range(3):  # one pattern, new values each time: the first orders, the others reuse it
        J, b = _grid_laplacian(20, seed)
        x = solver.solve(J, b)
        assert np.linalg.norm(J @ x - b) < 1e-12 * np.linalg.norm(b)
        assert (solver._pattern.perm is not None) and sorted(solver._pattern.perm) == list(range(400))
    kept = solver._pattern
    J, b = _grid_laplacian(12, 0)  # a new pattern (another grid): ordered anew
    x = solver.solve(J, b)
    assert solver._pattern is not kept and np.linalg.norm(J @ x - b) < 1e-12 * np.linalg.norm(b)
    empty = sp.csc_matrix((np.array([2.0, 0.0, 3.0]), np.array([0, 1, 2]), np.array([0, 1, 2, 3])), shape=(3, 3))
    with pytest.raises(RuntimeError, match="singular"):  # a zero row stays singular for SuperLU to report
        solver.solve(empty, np.ones(3))


needs_cvxopt = pytest.mark.skipif(find_spec("cvxopt") is None, reason="cvxopt (CHOLMOD) not installed")


@needs_cvxopt
def test_cholmod_gmres_reaches_the_forcing_term_and_the_exact_answer():
    from rheoflow.solvers.linear import CholmodGmres

    solver = CholmodGmres()
    J, b = _grid_laplacian(30, 1)
    J = -J  # the Newton matrices' sign: a negative diagonal
    exact = SuperLU().solve(J, b)
    solver.forcing = 1e-10  # a tight forcing term: GMRES to the LU's answer
    x = solver.solve(J, b)
    assert np.linalg.norm(J @ x - b) <= 1e-9 * np.linalg.norm(b)
    assert np.allclose(x, exact, rtol=0, atol=1e-8 * np.max(np.abs(exact)))
    solver.forcing = 0.1  # an inexact Newton step: only to a tenth of the residual, in fewer iterations
    before = solver.iterations
    loose = solver.solve(J, b)
    assert np.linalg.norm(J @ loose - b) <= 0.1 * np.linalg.norm(b)
    assert 0 < solver.iterations - before < before
    for no_term in (0, None):  # no forcing term (any caller but Newton's full steps): SuperLU's answer
        solver.forcing = no_term
        assert np.allclose(solver.solve(J, b), exact, rtol=0, atol=1e-12 * np.max(np.abs(exact)))
    assert solver.fallbacks == 0


@needs_cvxopt
def test_cholmod_gmres_solves_a_symmetric_matrix_exactly_by_its_own_cholesky_factor():
    """The P1 primal-dual Jacobian is symmetric: its Cholesky factor is exact, even for a loose forcing
    term (no GMRES), and replaces SuperLU's factorisation where an exact solve is asked for."""
    from rheoflow.solvers.linear import CholmodGmres

    A, b = _grid_laplacian(30, 2)
    J = (-(A + A.T) / 2).tocsc()  # symmetric, negative definite
    assert (J != J.T).nnz == 0
    exact = SuperLU().solve(J, b)
    solver = CholmodGmres()
    for forcing in (None, 0.1):
        solver.forcing = forcing
        x = solver.solve(J, b)
        assert np.linalg.norm(J @ x - b) <= 1e-12 * np.linalg.norm(b)
        assert np.allclose(x, exact, rtol=0, atol=1e-12 * np.max(np.abs(exact)))
    assert solver.cholesky_solves == 2 and solver.iterations == 0 and solver.fallbacks == 0
    assert "2 symmetric solves by Cholesky" in solver.describe()
    off = J.indptr[0] + np.flatnonzero(J.indices[J.indptr[0]:J.indptr[1]] != 0)[0]  # column 0, below the diagonal
    J.data[off] *= 1 + 1e-15  # no longer exactly symmetric: an exact solve is SuperLU's again
    solver.forcing = None
    solver.solve(J, b)
    assert solver.cholesky_solves == 2


@needs_cvxopt
def test_cholmod_gmres_shifts_an_indefinite_symmetric_part_and_falls_back_to_superlu():
    from rheoflow.solvers.linear import CholmodGmres

    n = 200
    rng = np.random.default_rng(3)
    lap = sp.diags([-1.0, 3.0, -1.0], [-1, 0, 1], shape=(n, n))
    skew = sp.diags([-1.0, 1.0], [-1, 1], shape=(n, n))
    J = (-(lap + 0.2 * skew)).tocsc()  # a negative definite symmetric part, as the Newton matrices'
    b = rng.normal(size=n)
    solver = CholmodGmres()
    solver.forcing = 1e-10
    x = solver.solve(J, b)
    assert np.linalg.norm(J @ x - b) <= 1e-9 * np.linalg.norm(b) and solver.shifted == 0
    # the (0, 1) pair: symmetric part [[3, 4], [4, 3]] there, indefinite; antisymmetric part 6,
    # whose row sums shift the diagonal to [[6, 4], [4, 6]]
    pair = sp.csc_matrix(([5.0 + 6.0, 5.0 - 6.0], ([0, 1], [1, 0])), shape=(n, n))
    J2 = (J - pair).tocsc()
    x = solver.solve(J2, b)
    assert np.linalg.norm(J2 @ x - b) <= 1e-9 * np.linalg.norm(b)
    assert solver.shifted == 1 and solver.fallbacks == 0
    mixed = sp.diags(np.where(np.arange(n) % 2, 1.0, -1.0)).tocsc()  # no definite symmetric part at all
    assert np.allclose(solver.solve(mixed, b), mixed @ b) and solver.fallbacks == 1
    assert "1 solves by SuperLU" in solver.describe()


@needs_cvxopt
def test_cholmod_gmres_keeps_the_heap_answer():
    base = {"geometry": {"kind": "heap", "depth": 0.02}, "solver": {"cells": [40, 40], "rtol": 1e-10}}
    lu = rheoflow.run({**base, "solver": {**base["solver"], "linear_solver": "superlu"}})
    ch = rheoflow.run({**base, "solver": {**base["solver"], "linear_solver": "cholmod_gmres"}})
    assert lu.converged and ch.converged and "CHOLMOD" in ch.attrs["linear_solver"]
    assert ch.diagnostics["Q_star"] == pytest.approx(lu.diagnostics["Q_star"], rel=1e-9)
    assert np.max(np.abs(ch.u - lu.u)) <= 1e-8 * np.max(np.abs(lu.u))


def test_cholmod_gmres_without_cvxopt_says_what_to_install(monkeypatch):
    import sys

    from rheoflow.solvers import linear

    monkeypatch.setattr(linear, "_CVXOPT", None)
    monkeypatch.setitem(sys.modules, "cvxopt", None)  # as if not installed
    solver = linear.CholmodGmres()
    solver.forcing = 0.1
    J, b = _grid_laplacian(5, 0)
    with pytest.raises(NotConvergedError, match=r"^linear solver cholmod_gmres needs cvxopt: pip install"):
        solver.solve(-J, b)


def test_auto_follows_its_stated_rule_in_order():
    """Auto's docstring (and README, docs/numerics.md): saddle_lu for a zero-diagonal block (block_schur from
    BLOCK_FROM unknowns), banded for a
    narrow band or small band work, never amg by default, cholmod_gmres for a large one-field matrix where
    cvxopt is installed (never for a coupled one), superlu otherwise."""
    from rheoflow.solvers.linear import cholmod_available

    def laplacian(n):  # the 5-point Laplacian of an n x n grid: bandwidth n
        one = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
        return (sp.kron(sp.identity(n), one) + sp.kron(one, sp.identity(n))).tocsr()

    a = laplacian(4)
    b = sp.csr_matrix(np.ones((1, 16)))
    saddle = sp.bmat([[a, b.T], [b, None]]).tocsr()
    assert Auto().choose(saddle) == "saddle_lu"
    big = laplacian(180)  # 32,400 unknowns and one constraint: from BLOCK_FROM, block_schur
    big_saddle = sp.bmat([[big, sp.csr_matrix(np.ones((1, big.shape[0]))).T],
                          [sp.csr_matrix(np.ones((1, big.shape[0]))), None]]).tocsr()
    assert big_saddle.shape[0] >= Auto.BLOCK_FROM and Auto().choose(big_saddle) == "block_schur"
    skewed = sp.bmat([[big + sp.diags([0.1], [1], shape=big.shape), sp.csr_matrix(np.ones((1, big.shape[0]))).T],
                      [sp.csr_matrix(np.ones((1, big.shape[0]))), None]]).tocsr()
    assert Auto().choose(skewed) == "saddle_lu"  # a non-symmetric velocity block (a Newton matrix) stays
    assert Auto().choose(laplacian(30)) == "banded"  # 900 unknowns, bandwidth 30: small band work
    assert Auto().choose(sp.diags([1.0, 4.0, 1.0], [-1, 0, 1], shape=(200_000, 200_000)).tocsr()) == "banded"
    wide = laplacian(210)  # 44,100 unknowns, band work 44,100 x 210 x 421 = 3.9e9 > BAND_WORK
    assert wide.shape[0] >= Auto.CHOLMOD_FROM and Auto.AMG_FROM is None
    assert Auto().choose(wide) == ("cholmod_gmres" if cholmod_available() else "superlu")
    coupled = Auto()
    coupled.coupled = True
    assert coupled.choose(wide) == "superlu"
