"""Linear solvers for the Newton systems ``J dx = -R``, chosen by ``solver.linear_solver``.

A linear solver is a small class with a ``solve(J, rhs)`` method and a ``name`` recorded in every
result; it registers under the ``rheoflow.linear_solvers`` entry point like any plugin (docs/plugins.md
shows a PETSc one). Built in:

- ``superlu``: sparse LU by SuperLU (``scipy.sparse.linalg.splu``) with the
  ``MMD_AT_PLUS_A`` column ordering, which suits these structurally symmetric matrices better than the
  default COLAMD (1.7-1.8x faster on the heap, docs/physics.md section 9), computed once per sparsity
  pattern and kept for the pattern's later factorisations; rows and columns equilibrated, threshold
  pivoting, no supernode relaxation (:class:`SuperLU`).
- ``banded``: LAPACK's banded LU with partial pivoting (``gtsv`` for a tridiagonal matrix, the Jacobian
  of every 1-D problem; ``gbsv`` otherwise) in buffers reused from solve to solve, for matrices whose
  bandwidth is at most ``MAX_BANDWIDTH`` (``auto`` also hands it wider bands, by their work).
  It needs no fill-reducing ordering and no workspace beyond the band: SuperLU allocates and frees
  about 1 MB of workspace per factorisation even for a 400-unknown tridiagonal matrix, which glibc
  returns to the system and the next factorisation faults in again (page faults were most of the
  cost of the 400-cell Bingham film's solves).
- ``amg``: GMRES preconditioned by one V-cycle of classical algebraic multigrid (pyamg, an optional
  dependency: ``pip install rheoflow[amg]``): no fill, but on the heap's Newton matrices slower than
  the LU at every size measured (up to 184,320 unknowns; :class:`AMG`).
- ``auto`` (default): chooses per matrix pattern by the rule of :class:`Auto` (``saddle_lu`` for an
  in-plane velocity-pressure matrix, ``block_schur`` (:mod:`rheoflow.solvers.saddle_block`) for a large
  one, ``banded`` for a narrow band or a small band work, ``cholmod_gmres``
  for a large one-field matrix where cvxopt is installed, else ``superlu``); the choice is recorded in
  the result (``linear_solver = "auto: ..."``).
- ``gmres_ilu``: restarted GMRES preconditioned by an incomplete LU factorisation (``spilu``), to a
  relative residual of ``RTOL`` (Saad, Iterative Methods for Sparse Linear Systems, 2003, ch. 6 and 10).
  It trades the LU's fill for iterations; an inexact Newton step that is accurate to ``RTOL`` keeps
  Newton's convergence.
"""
from __future__ import annotations

import sys

from abc import ABC, abstractmethod

import numpy as np

from ..errors import NotConvergedError


class LinearSolver(ABC):
    """Solves ``J x = rhs`` for a sparse square ``J`` (CSC)."""

    name: str = "linear solver"
    keep_last: bool = False  # keep the last factorisation for solve_again (set by a coupled Newton)
    coupled: bool = False  # the matrices are block Jacobians of several fields (set by a coupled Newton)

    @abstractmethod
    def solve(self, J, rhs) -> np.ndarray:
        """The solution; raises :class:`~rheoflow.errors.NotConvergedError` if it cannot find one."""

    forcing: float | None = None
    """The relative residual an inexact solve must reach (set by an inexact Newton), None: exact."""

    def takes_forcing(self, J) -> bool:
        """Whether this solver solves ``J`` inexactly to a :attr:`forcing` term (``cholmod_gmres``; ``auto``
        where it chose it). Default: no (every solve is exact)."""
        return False

    def solve_again(self, rhs) -> np.ndarray | None:
        """``J^-1 rhs`` with the matrix of the last :meth:`solve`, from its kept factorisation
        (``keep_last``), without factorising again; None where the solver keeps none."""
        return None

    def describe(self) -> str:
        return self.name


class SuperLU(LinearSolver):
    """Sparse direct LU (SuperLU, MMD_AT_PLUS_A ordering) of the row- and column-equilibrated matrix
    with threshold pivoting.

    Equilibration (each row, then each column, divided by its largest entry) and a pivot threshold of
    ``DIAG_PIVOT_THRESH`` keep the fill-reducing ordering: with partial pivoting on the raw matrix, a
    coupled fluidity system, whose viscosity spans orders of magnitude between flowing and static
    zones, pivoted off the diagonal and filled 15 times more (heap 36 x 40, nonlocal_fluidity:
    1.09e6 against 5.5e4 nonzeros in L + U, 0.27 s against 0.003 s); single-field systems keep
    their fill.

    The ordering depends on the pattern alone, and a Newton iteration keeps its pattern: it is
    computed by the first factorisation of a pattern, and every later one factorises the matrix
    permuted by it (symmetrically, as SuperLU's symmetric mode does) with the ``NATURAL`` ordering,
    the same factorisation without the ordering's cost. The equilibration and the permutation are one
    gather each through index arrays kept per pattern (heap 576 x 640, 184,320 unknowns: 1.0 s per
    factorisation against 1.5 s; docs/performance.md)."""

    PERMC_SPEC = "MMD_AT_PLUS_A"
    DIAG_PIVOT_THRESH = 0.1
    # no supernode relaxation and panels of one column: these 5- and 9-point patterns have small
    # supernodes, and SuperLU's defaults padded them (one BLAS thread, per factorisation: heap mu(I)
    # 2,880 unknowns 5.6 -> 4.3 ms; coupled NGF 5,760 unknowns 12.6 -> 10.7 ms, 23,040: 73 -> 60 ms)
    RELAX = 1
    PANEL_SIZE = 1
    name = (f"scipy.sparse.linalg.splu (SuperLU, permc_spec={PERMC_SPEC}, equilibrated, "
            f"diag_pivot_thresh={DIAG_PIVOT_THRESH:g}, relax={RELAX}, panel_size={PANEL_SIZE})")

    def __init__(self):
        self._pattern = None  # _Pattern of the last matrix
        self._last = None  # (lu, rows, cols, perm) of the last factorisation, where keep_last

    def solve(self, J, rhs):
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla

        J = J.tocsc()
        if not J.has_canonical_format:
            J.sum_duplicates()
        self._last = None  # a kept factorisation is freed before the next one is made
        pattern = self._pattern
        if pattern is None or not pattern.fits(J):
            pattern = self._pattern = _Pattern(J)
        data, rows, cols = pattern.equilibrated(J.data)
        if pattern.perm is None:  # first matrix of this pattern: SuperLU orders it, the order is kept
            lu = spla.splu(sp.csc_matrix((data, J.indices, J.indptr), shape=J.shape),
                           permc_spec=self.PERMC_SPEC, diag_pivot_thresh=self.DIAG_PIVOT_THRESH,
                           relax=self.RELAX, panel_size=self.PANEL_SIZE)
            x, perm_c = cols * lu.solve(rows * rhs), lu.perm_c
            del lu, data  # the factors are freed before the permutation's index arrays are built
            pattern.keep_order(perm_c)
            return x
        A = sp.csc_matrix((data[pattern.gather], pattern.indices, pattern.indptr), shape=J.shape)
        del data  # one copy of the matrix while SuperLU factorises it
        lu = spla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=self.DIAG_PIVOT_THRESH,
                       relax=self.RELAX, panel_size=self.PANEL_SIZE, options={"SymmetricMode": True})
        factors = (lu, rows, cols, pattern.perm)
        if self.keep_last:
            self._last = factors
        return _apply(factors, rhs)

    def solve_again(self, rhs):
        return None if self._last is None else _apply(self._last, rhs)


def _apply(factors, rhs):
    """``J^-1 rhs`` from SuperLU's factors of the equilibrated, permuted ``P (rows J cols) P^T``."""
    lu, rows, cols, perm = factors
    x = np.empty(len(rhs))
    x[perm] = lu.solve((rows * rhs)[perm])
    return cols * x


def same_pattern(B, indices, indptr) -> bool:
    """True if the compressed matrix ``B`` has the sparsity pattern ``(indices, indptr)`` (the same arrays,
    or equal ones): a Newton iteration keeps its patterns, and what is built per pattern is reused."""
    return B.indices is indices or (len(B.indices) == len(indices) and np.array_equal(B.indptr, indptr)
                                    and np.array_equal(B.indices, indices))


class _Pattern:
    """Index arrays of one CSC sparsity pattern: its rows' entries in row order (for the row maxima),
    and once known, the symmetric permutation of the fill-reducing order as a gather of the data."""

    def __init__(self, J):
        self.key = (J.shape, J.indices, J.indptr)  # not copied: a Jacobian's pattern is not changed in place
        n = J.shape[0]
        self.counts = np.diff(J.indptr)
        self.col_starts = J.indptr[:-1][self.counts > 0]
        self.by_row = np.argsort(J.indices, kind="stable").astype(_index_type(len(J.indices)))
        row_counts = np.bincount(J.indices, minlength=n)
        self.row_starts = np.concatenate(([0], np.cumsum(row_counts)[:-1]))[row_counts > 0]
        self.rows_used, self.cols_used = row_counts > 0, self.counts > 0
        self.perm = None

    def fits(self, J) -> bool:
        shape, indices, indptr = self.key
        return J.shape == shape and same_pattern(J, indices, indptr)

    def equilibrated(self, data):
        """The data scaled by ``rows`` (1 / the largest entry of each row), then by ``cols`` (of each
        column): ``(data, rows, cols)``; 1 where a row or column is empty or zero."""
        shape, indices, _ = self.key
        a = np.abs(data)
        rows = np.ones(shape[0])
        rows[self.rows_used] = np.maximum.reduceat(a[self.by_row], self.row_starts)
        rows = 1.0 / np.where(rows > 0, rows, 1.0)
        scaled = data * rows[indices]
        cols = np.ones(shape[1])
        cols[self.cols_used] = np.maximum.reduceat(np.abs(scaled), self.col_starts)
        cols = 1.0 / np.where(cols > 0, cols, 1.0)
        scaled *= np.repeat(cols, self.counts)
        return scaled, rows, cols

    def keep_order(self, perm_c) -> None:
        """Keep SuperLU's column order ``perm_c`` as the symmetric permutation ``P A P^T`` of the
        pattern: its indices and the gather that takes the data there."""
        import scipy.sparse as sp

        shape, indices, indptr = self.key
        perm = np.argsort(perm_c)
        position = sp.csc_matrix((np.arange(1, len(indices) + 1, dtype=float), indices, indptr), shape=shape)
        permuted = position[perm][:, perm].tocsc()
        permuted.sort_indices()
        self.gather = (permuted.data - 1).astype(_index_type(len(indices)))
        self.indices, self.indptr, self.perm = permuted.indices, permuted.indptr, perm


def _index_type(n: int):
    """The narrowest integer type that indexes ``n`` entries (int32 halves the per-pattern arrays)."""
    return np.int32 if n < 2**31 else np.int64


class GmresILU(LinearSolver):
    """GMRES preconditioned by incomplete LU (scipy.sparse.linalg.gmres + spilu)."""

    RTOL = 1e-12
    DROP_TOL = 1e-5
    FILL_FACTOR = 20
    RESTART = 60
    name = f"scipy.sparse.linalg.gmres (rtol={RTOL:g}, restart={RESTART}) + spilu (drop_tol={DROP_TOL:g})"

    def solve(self, J, rhs):
        import scipy.sparse.linalg as spla

        ilu = spla.spilu(J, drop_tol=self.DROP_TOL, fill_factor=self.FILL_FACTOR, permc_spec="MMD_AT_PLUS_A")
        M = spla.LinearOperator(J.shape, ilu.solve)
        x, info = spla.gmres(J, rhs, M=M, rtol=self.RTOL, atol=0.0, restart=self.RESTART, maxiter=20)
        if info != 0:
            raise NotConvergedError(f"linear solver gmres_ilu: no convergence to {self.RTOL:g} "
                                    f"(info {info}); use solver.linear_solver: superlu")
        return x


def _bandwidths(J) -> tuple[int, int]:
    """(lower, upper) bandwidths of a CSC matrix from its pattern alone."""
    cols = np.repeat(np.arange(J.shape[1]), np.diff(J.indptr))
    offset = J.indices.astype(np.int64) - cols  # row - column
    return (int(max(offset.max(initial=0), 0)), int(max(-offset.min(initial=0), 0)))


class Banded(LinearSolver):
    """Banded LU with partial pivoting (LAPACK ``gtsv`` / ``gbsv``), allocation-free per solve.

    The band is stored in buffers made once per sparsity pattern and refilled in place, and LAPACK
    factorises them in place: a Newton iteration then allocates nothing per linear solve but the
    solution vector, so glibc has no freed workspace to hand back to the system and fault in again
    (SuperLU allocates its whole workspace on every factorisation)."""

    MAX_BANDWIDTH = 8  # accepted by ``banded`` itself on any size; ``auto`` also goes by the work
    name = "LAPACK banded LU (gtsv if tridiagonal, else gbsv)"

    def __init__(self, max_bandwidth: int | None = None):
        self.max_bandwidth = self.MAX_BANDWIDTH if max_bandwidth is None else max_bandwidth
        self._pattern = None  # (indices, indptr, lower, upper, positions in the buffer, buffer)

    def _layout(self, J):
        cached = self._pattern
        if cached is not None and (cached[0] is J.indices or (
                len(cached[0]) == len(J.indices) and np.array_equal(cached[0], J.indices)
                and np.array_equal(cached[1], J.indptr))):
            return cached
        if not J.has_canonical_format:
            J.sum_duplicates()
        lower, upper = _bandwidths(J)
        if max(lower, upper) > self.max_bandwidth:
            raise NotConvergedError(f"linear solver banded: bandwidth {max(lower, upper)} exceeds "
                                    f"{self.max_bandwidth}; use solver.linear_solver: auto or superlu")
        n = J.shape[1]
        cols = np.repeat(np.arange(n, dtype=np.int64), np.diff(J.indptr))
        rows = J.indices.astype(np.int64)
        if lower == upper == 1:  # gtsv: sub-, main and super-diagonal, one buffer of 3 n
            buffer = np.zeros(3 * n)
            offset = rows - cols  # -1, 0, 1
            where = np.where(offset == 1, cols, np.where(offset == 0, n + cols, 2 * n + rows))
        else:  # gbsv, column-major band with kl extra rows for the fill: AB[kl + ku + i - j, j]
            height = 2 * lower + upper + 1
            buffer = np.zeros((height, n), order="F")
            where = (lower + upper + rows - cols) + cols * height
        self._pattern = (J.indices, J.indptr, lower, upper, where, buffer)
        return self._pattern

    def solve(self, J, rhs):
        from scipy.linalg import lapack

        J = J.tocsc()
        _, _, lower, upper, where, buffer = self._layout(J)
        n = J.shape[0]
        flat = buffer.reshape(-1, order="A")  # a view in memory order (C for gtsv, F for gbsv)
        flat[:] = 0.0
        flat[where] = J.data
        b = np.array(rhs, dtype=float)
        if lower == upper == 1:
            _, _, _, x, info = lapack.dgtsv(flat[:n - 1], flat[n:2 * n], flat[2 * n:3 * n - 1], b,
                                            overwrite_dl=1, overwrite_d=1, overwrite_du=1, overwrite_b=1)
        else:
            _, _, x, info = lapack.dgbsv(lower, upper, buffer, b, overwrite_ab=1, overwrite_b=1)
        if info != 0:
            raise NotConvergedError(f"linear solver banded: singular matrix (LAPACK info {info})")
        return x


class AMG(LinearSolver):
    """GMRES preconditioned by one V-cycle of classical (Ruge-Stueben) algebraic multigrid (pyamg), to a
    relative residual ``RTOL``.

    The Newton matrix of the antiplane flow is a weighted Laplacian (symmetric positive definite in its
    Picard part) plus a nonsymmetric correction per face; GMRES absorbs the nonsymmetry. Measured on
    the heap's Newton matrices at 11,520 / 46,080 / 184,320 unknowns (docs/numerics.md): Ruge-Stueben
    needs 8-85 GMRES iterations and 0.2-7.8 s, smoothed aggregation (symmetric or nonsymmetric
    strength) 18-181 iterations and 0.2-24 s; SuperLU 0.1 / 0.5-0.6 / 2.0-3.3 s. The regularised
    viscosity jumps by orders of magnitude across every yield surface, which no aggregation captures
    well, so ``auto`` does not choose it; it is there for memory-bound grids (no fill)."""

    RTOL = 1e-10
    RESTART = 40
    MAX_RESTARTS = 10
    name = f"scipy.sparse.linalg.gmres (rtol={RTOL:g}) + pyamg ruge_stuben V-cycle"

    def solve(self, J, rhs):
        try:
            import pyamg
        except ImportError:
            raise NotConvergedError("linear solver amg needs pyamg: pip install 'rheoflow[amg]'") from None
        import scipy.sparse.linalg as spla

        J = J.tocsr()
        ml = pyamg.ruge_stuben_solver(J)
        x, info = spla.gmres(J, rhs, M=ml.aspreconditioner(cycle="V"), rtol=self.RTOL, atol=0.0,
                             restart=self.RESTART, maxiter=self.MAX_RESTARTS)
        if info != 0:
            raise NotConvergedError(f"linear solver amg: no convergence to {self.RTOL:g} "
                                    f"(info {info}); use solver.linear_solver: superlu")
        return x


def _installed(module: str) -> bool:
    from importlib.util import find_spec

    return find_spec(module) is not None


def amg_available() -> bool:
    return _installed("pyamg")


class Auto(LinearSolver):
    """Chooses per matrix pattern: saddle_lu (block_schur when large) for in-plane velocity-pressure matrices, banded for narrow bands
    or small band work, cholmod_gmres for one-field matrices from 40,000 unknowns if cvxopt is installed,
    superlu otherwise.

    The rule, in order (:meth:`choose`; :meth:`describe` names what it chose):

    1. for a matrix with rows of zero diagonal (the continuity rows of an in-plane velocity-pressure
       system: no band solver or Cholesky applies), ``block_schur`` from :attr:`BLOCK_FROM` unknowns where
       the velocity block is symmetric (a Newtonian fluid, a frozen viscosity), else ``saddle_lu``;
    2. ``banded`` where the bandwidth is at most ``Banded.MAX_BANDWIDTH`` (every 1-D problem) or the
       band's work ``n kl (kl + ku + 1)`` is at most :attr:`BAND_WORK` (2-D grids up to about 30,000
       unknowns, 1.2-14x faster than SuperLU as measured);
    3. ``amg`` from :attr:`AMG_FROM` unknowns where pyamg is installed, if that is set (by default never:
       slower than the LU at every size measured);
    4. ``cholmod_gmres`` for a one-field (not coupled) matrix of :attr:`CHOLMOD_FROM` unknowns or more
       where cvxopt is installed (``pip install 'rheoflow[cholmod]'``);
    5. ``superlu`` otherwise."""

    AMG_FROM = None  # unknowns from which to choose amg: never, as measured (see AMG)
    BLOCK_FROM = 30_000
    """Unknowns of a saddle-point matrix with a symmetric velocity block from which block_schur (GMRES on
    the exact velocity block and the lumped Schur complement) takes over from saddle_lu. Measured, one run
    each, block_schur against saddle_lu: Newtonian cavity at 128^2 (49,000 unknowns) 2.4-3.6 / 3.5-4.0 s, at
    256^2 (196,000) 8.3 / 21.8 s. Newton matrices of a yield-stress law (non-symmetric velocity block) are
    mixed: Bingham cavity Bn 20 at 64^2 17.3 / 14.3 s, at 128^2 80 / 119 s, but the Bingham cylinder at
    Bn 100 (160 x 80, 77,000 unknowns) 135 / 50 s, so they stay with saddle_lu."""
    CHOLMOD_FROM = 40_000
    """Unknowns from which a one-field matrix too wide for the band goes to cholmod_gmres (if cvxopt is
    installed). Measured with auto, one run each: the heap's finest grids of 46,080 (288 x 320), 184,320 and
    500,000 unknowns ran 1.17x, 1.20x and 1.29x faster than with SuperLU (docs/scaling.md); the split-bottom
    cell 240 x 96 (23,040 unknowns, strongly damped Newton steps whose inexact tries are thrown away) ran
    2.1x slower (13.2 s against 6.4 s), so it stays with SuperLU."""
    # banded LU's work n kl (kl + ku + 1) up to which auto takes it: measured on heap Jacobians (half channel,
    # one BLAS thread), banded against SuperLU per solve: 288 cells 0.05 / 0.71 ms, 2,880 cells 1.4 / 5.1 ms,
    # 11,520 cells (work 1.2e8) 20 / 36 ms, 24,000 (4.9e8) 100 / 129 ms, 46,080 (1.9e9) 303 / 355 ms; kept
    # below the last for the band's memory (n (2 kl + ku + 1) doubles: 161 MB there)
    BAND_WORK = 1e9
    name = "auto"

    def __init__(self):
        self._solvers = {}
        self._pattern = None
        self.chosen = None

    def choose(self, J) -> str:
        if constraint_rows(J).size:  # a saddle point (in-plane velocity and pressure): no band, no Cholesky
            return "block_schur" if J.shape[0] >= self.BLOCK_FROM and _symmetric_velocity_block(J) else "saddle_lu"
        lower, upper = _bandwidths(J)
        if max(lower, upper) <= Banded.MAX_BANDWIDTH or J.shape[0] * lower * (lower + upper + 1) <= self.BAND_WORK:
            return "banded"
        if self.AMG_FROM is not None and J.shape[0] >= self.AMG_FROM and amg_available():
            return "amg"
        # not for a coupled block Jacobian: its symmetric part does not precondition the (u, g) coupling
        # (NGF heap 72 x 80: 11 of 20 solves fell back to SuperLU, 17 Newton steps instead of 16, x1.15 time)
        if (self.CHOLMOD_FROM is not None and not self.coupled and J.shape[0] >= self.CHOLMOD_FROM
                and cholmod_available()):
            return "cholmod_gmres"
        return "superlu"

    forcing = None  # handed to the chosen solver if it takes one (Newton's Eisenstat-Walker term)

    def takes_forcing(self, J) -> bool:
        return self._kind(J) == "cholmod_gmres"

    def _kind(self, J) -> str:
        if self._pattern is None or self._pattern[0] is not J.indices or self._pattern[1] != J.shape:
            self._pattern = (J.indices, J.shape, self.choose(J))
        return self._pattern[2]

    def solve(self, J, rhs):
        kind = self._kind(J)
        for other in [k for k, v in self._solvers.items() if k != kind and isinstance(v, LinearSolver)]:
            # a grid sequence does not come back to a coarser pattern: its solver's buffers and
            # factors are freed before the finer grid's factorisations (heap 1000 x 1000: the
            # 125 x 250 grid's band, 94 MB), its name kept for describe()
            self._solvers[other] = self._solvers[other].describe()
        if not isinstance(self._solvers.get(kind), LinearSolver):
            # no cap of its own: choose() took the band by its work, on every pattern (a cap sized on the
            # coarsest grid of a sequence refused the next: NGF heap from 3 x 8 cells, "bandwidth 55 exceeds 50")
            self._solvers[kind] = Banded(max_bandwidth=sys.maxsize) if kind == "banded" else \
                {"amg": AMG, "superlu": SuperLU, "cholmod_gmres": CholmodGmres, "saddle_lu": SaddleLU,
                 "block_schur": _block_schur}[kind]()
        self.chosen = self._solvers[kind]
        self.chosen.keep_last, self.chosen.coupled = self.keep_last, self.coupled
        if kind == "cholmod_gmres":
            self.chosen.forcing = self.forcing
        return self.chosen.solve(J, rhs)

    def solve_again(self, rhs):
        return self.chosen.solve_again(rhs) if self.chosen is not None else None

    def describe(self) -> str:
        used = [s if isinstance(s, str) else s.describe() for s in self._solvers.values()]
        return "auto: " + ("; ".join(used) if used else "no linear solve")


def _symmetric_velocity_block(J) -> bool:
    """Whether the block of ``J`` before its first constraint row is symmetric (to round-off)."""
    m = int(constraint_rows(J)[0])
    A = _sp.csr_matrix(J[:m, :m])
    return abs(A - A.T).max() <= 1e-12 * abs(A).max()


def _block_schur():
    from ..registry import REGISTRIES  # by its registered name: rheoflow.solvers.saddle_block builds on this module

    return REGISTRIES["linear_solver"].get("block_schur")()


def cholmod_available() -> bool:
    return _installed("cvxopt")


class CholmodGmres(LinearSolver):
    """GMRES on ``J``, right-preconditioned by the sparse Cholesky factor (CHOLMOD, supernodal, through
    cvxopt) of its symmetric part, to a relative residual ``forcing`` (set per Newton step by the
    Eisenstat-Walker rule, :meth:`rheoflow.solvers.newton.Newton.forcing`, not below ``RTOL``). Without
    one (``forcing`` None or 0: any caller but Newton's full steps) the solve is exact, by
    :class:`SuperLU` (its ordering kept per pattern as always). A matrix exactly equal to its transpose
    (the P1 primal-dual Jacobian, symmetrised: :class:`~rheoflow.solvers.primal_dual.TrianglePrimalDual`)
    is solved by its own Cholesky factor, exactly, with or without a forcing.

    The antiplane Newton matrix is a weighted Laplacian (its symmetric part definite, of the sign of
    its diagonal) plus a small nonsymmetric part: the 9-point tangential coupling of the ``g g^T/|g|``
    term and the primal-dual block ``w g^T/|g|`` (symmetric once ``w`` is parallel to ``g``, at the
    solution). On the heap 576 x 640's finest-grid matrices (184,320 unknowns, ``|J - J^T| / |J|`` =
    3-7e-4) the Cholesky factorisation takes 0.15-0.2 s against SuperLU's 0.85 s, and GMRES reaches
    1e-2 in 5-7 iterations of ~26 ms (docs/numerics.md, linear solvers). Where the nonsymmetric part
    makes the symmetric one indefinite (CHOLMOD refuses it: a few steps after a drop in eps), the
    factor is that of ``S + SHIFT diag(sum_j |K_ij|)``, ``K`` the antisymmetric part (a Gershgorin
    shift; 7-9 iterations to 1e-2 there). A pattern that is not structurally symmetric, a shifted
    matrix still refused, or a GMRES that does not reach the tolerance in ``MAX_RESTARTS`` cycles is
    solved by :class:`SuperLU` instead; :attr:`fallbacks` counts them."""

    RTOL = 1e-10
    RESTART = 30
    MAX_RESTARTS = 3
    SHIFT = 0.5
    name = (f"scipy.sparse.linalg.gmres (Eisenstat-Walker forcing, at least rtol={RTOL:g}) + CHOLMOD "
            f"Cholesky of the symmetric part (cvxopt); a symmetric matrix by its Cholesky factor alone, other "
            f"exact solves by SuperLU")

    def takes_forcing(self, J) -> bool:
        """True: :class:`~rheoflow.solvers.newton.Newton` sets :attr:`forcing` before each solve."""
        return True

    def __init__(self):
        self._pattern = None  # _SymmetricPart of the last matrix, or False if it has none
        self._key = None
        self.forcing = None
        self.iterations = 0  # GMRES iterations, all solves
        self.shifted = 0  # factorisations of the shifted symmetric part
        self.fallbacks = 0
        self.cholesky_solves = 0  # of a symmetric matrix, by its own factor (exact)
        self._exact = None

    def solve(self, J, rhs):
        import scipy.sparse.linalg as spla

        J = J.tocsc()
        if not J.has_canonical_format:
            J.sum_duplicates()
        if self._key is None or not same_pattern(J, *self._key):
            # a new pattern (the next grid): the last one's Cholesky factor is freed first
            self._key = self._pattern = None
        cholmod, matrix, spmatrix = _cvxopt()
        if self._key is None:
            self._key, self._pattern = (J.indices, J.indptr), _SymmetricPart.of(J, cholmod, matrix, spmatrix)
        part = self._pattern
        # a matrix equal to its transpose (the P1 primal-dual Jacobian, symmetrised) is its own
        # symmetric part: its Cholesky factor solves it exactly, where SuperLU took 4-5x as long
        symmetric = bool(part) and part.symmetric(J.data)
        if not self.forcing and not symmetric:  # an exact solve asked for
            return self._exact_solve(J, rhs)
        if not part:
            return self._fallback(J, rhs)
        # indefinite: shift the diagonal by the antisymmetric part's row sums (always tried unshifted
        # first: starting shifted once a pattern needed it took 45-90 GMRES iterations to 1e-5)
        for shift in (0.0,) if symmetric else (0.0, self.SHIFT):
            try:
                cholmod.numeric(part.matrix(J.data, shift), part.symbolic)
                break
            except ArithmeticError:
                continue
        else:
            return self._fallback(J, rhs)
        if shift:
            self.shifted += 1
        factor, scale = part.symbolic, part.sign

        def precondition(v):
            out = matrix(np.array(v, dtype=float).reshape(-1, 1))
            cholmod.solve(factor, out)
            return scale * np.asarray(out).ravel()

        if symmetric:
            self.cholesky_solves += 1
            return precondition(rhs)
        count = [0]
        rtol = max(self.RTOL, min(self.forcing, 0.5))
        # right preconditioning: GMRES minimises the true residual of J M^-1 y = rhs, x = M^-1 y
        # (left-preconditioned, its stopping test saw M^-1 r and restarted for the true one)
        operator = spla.LinearOperator(J.shape, lambda v: J @ precondition(v))
        y, info = spla.gmres(operator, rhs, rtol=rtol, atol=0.0, restart=self.RESTART,
                             maxiter=self.MAX_RESTARTS,
                             callback=lambda _: count.__setitem__(0, count[0] + 1), callback_type="pr_norm")
        self.iterations += count[0]
        if info != 0:
            return self._fallback(J, rhs)
        return precondition(y)

    def _fallback(self, J, rhs):
        self.fallbacks += 1
        return self._exact_solve(J, rhs)

    def _exact_solve(self, J, rhs):
        if self._exact is None:
            self._exact = SuperLU()
        return self._exact.solve(J, rhs)

    def describe(self) -> str:
        said = [f"{self.cholesky_solves} symmetric solves by Cholesky"] if self.cholesky_solves else []
        said += [f"{self.fallbacks} solves by SuperLU"] if self.fallbacks else []
        return self.name + (f" ({', '.join(said)})" if said else "")


class _SymmetricPart:
    """The lower triangle of ``sign (J + J^T)/2`` for one structurally symmetric CSC pattern, as
    gathers of ``J.data`` (``sign`` makes it positive on the diagonal), and its CHOLMOD symbolic factor."""

    @classmethod
    def of(cls, J, cholmod, matrix, spmatrix):
        """The part of ``J``'s pattern, or False where it has none (a pattern not structurally
        symmetric, a diagonal of mixed signs)."""
        import scipy.sparse as sp

        n = J.shape[0]
        position = sp.csc_matrix((np.arange(1, J.nnz + 1, dtype=float), J.indices, J.indptr), shape=J.shape)
        transpose = position.T.tocsc()
        transpose.sort_indices()
        if not (np.array_equal(transpose.indptr, J.indptr) and np.array_equal(transpose.indices, J.indices)):
            return False
        diagonal = J.diagonal()
        if not (np.all(diagonal < 0) or np.all(diagonal > 0)):
            return False
        self = cls()
        self.sign = -1.0 if diagonal[0] < 0 else 1.0
        self.n, self.rows = n, J.indices
        self.transpose = (transpose.data - 1).astype(_index_type(J.nnz))  # J^T's data = J.data[transpose]
        cols = np.repeat(np.arange(n, dtype=np.int64), np.diff(J.indptr))
        rows = J.indices.astype(np.int64)
        lower = rows >= cols
        self.lower = np.flatnonzero(lower).astype(_index_type(J.nnz))
        self.diagonal = np.flatnonzero(rows[lower] == cols[lower])  # in the lower triangle's order
        self.I, self.J = matrix(rows[lower]), matrix(cols[lower])
        self.matrix_type = spmatrix
        self.dense = matrix
        self.symbolic = cholmod.symbolic(self.matrix(J.data, 0.0))
        return self

    def symmetric(self, data) -> bool:
        """Whether the matrix of ``data`` on this pattern equals its transpose exactly."""
        return bool(np.array_equal(data, data[self.transpose]))

    def matrix(self, data, shift):
        """The lower triangle of ``sign (J + J^T)/2 + shift diag(sum_j |J_ij - J_ji|/2)`` (cvxopt)."""
        values = (0.5 * self.sign) * (data[self.lower] + data[self.transpose[self.lower]])
        if shift:
            skew = np.bincount(self.rows, weights=np.abs(data - data[self.transpose]), minlength=self.n)
            values[self.diagonal] += shift * 0.5 * skew
        return self.matrix_type(self.dense(values), self.I, self.J, (self.n, self.n))


def _cvxopt():
    """cvxopt's CHOLMOD and matrix types (imported on first use). Its wheel brings its own OpenBLAS,
    which runs one thread (threadpoolctl reports 1 on this 2-core machine, whatever the pinning), so
    it needs no pinning of its own."""
    global _CVXOPT
    if _CVXOPT is None:
        try:
            from cvxopt import cholmod, matrix, spmatrix
        except ImportError:
            raise NotConvergedError("linear solver cholmod_gmres needs cvxopt: pip install "
                                    "'rheoflow[cholmod]' (or solver.linear_solver: superlu)") from None

        cholmod.options["supernodal"] = 2  # supernodal: BLAS-3 on the dense blocks
        _CVXOPT = (cholmod, matrix, spmatrix)
    return _CVXOPT


_CVXOPT = None


# -- saddle points (velocity and pressure) ---------------------------------------------------------

import scipy.sparse as _sp  # noqa: E402
import scipy.sparse.linalg as _spla  # noqa: E402

SADDLE_SHIFT = 1e-6
"""The constraint block's shift relative to the diagonal of the Schur complement (row by row)."""
SADDLE_RTOL = 1e-13
"""Relative residual at which refinement stops."""
SADDLE_ACCEPT = 1e-10
"""Relative residual at which a refinement that no longer halves it stops too (round-off of the matrix)."""
SADDLE_SWEEPS = 30
"""Refinement sweeps allowed before GMRES, preconditioned by the same factors, takes over."""


def constraint_rows(J) -> np.ndarray:
    """Indices of the rows whose diagonal entry is zero (the constraints of a saddle point)."""
    return np.flatnonzero(J.diagonal() == 0)


class SaddleLU(LinearSolver):
    """Quasi-definite LU of a saddle-point matrix (SuperLU, symmetric mode, ``MMD_AT_PLUS_A``, no
    pivoting) with the constraint block shifted, and iterative refinement on the true matrix.

    The in-plane Stokes Jacobian ``[[A, G], [C, 0]]`` has a zero diagonal on its constraint rows
    (continuity, the pressure gauge). Sparse LU with threshold pivoting must then pivot off the diagonal,
    away from the fill-reducing ordering: SuperLU filled the 256 x 256 lid-driven cavity's matrix so that
    one factorisation took 47 s (COLAMD, partial pivoting). Shifting the constraint block by a small
    ``-delta`` makes the matrix quasi-definite (Vanderbei, SIAM J. Optim. 5, 100 (1995)): every symmetric
    permutation has a factorisation without pivoting, so the ordering of ``A + A^T`` (SuperLU's
    ``MMD_AT_PLUS_A``) is kept (8 s). The shifted factors then solve the true matrix by iterative
    refinement, each sweep reducing the error by about ``delta / (delta + s)``, ``s`` the Schur complement's
    scale: ``delta = SHIFT * s`` leaves two sweeps to round-off (cavity 128 to 512 cells a side)."""

    name = (f"saddle-point LU: SuperLU (MMD_AT_PLUS_A, symmetric mode, no pivoting) of the matrix with its "
            f"constraint block shifted by {SADDLE_SHIFT:g} of the Schur scale, refined to {SADDLE_RTOL:g}")

    def __init__(self):
        self.sweeps = 0  # refinement sweeps of the last solve

    def solve(self, J, rhs):
        J = _sp.csc_matrix(J)
        shift = self._shift(J)
        try:
            lu = _spla.splu((J + _sp.diags(shift)).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                            options=dict(SymmetricMode=True))
        except RuntimeError as exc:
            raise NotConvergedError(f"saddle-point LU failed: {exc}") from None
        self._last = (J, lu)
        return self._refined(J, lu, rhs)

    def solve_again(self, rhs):
        """``J^-1 rhs`` with the last matrix's factors (refined on it): the exact in-plane route's u-steps,
        whose matrix does not change."""
        return None if self._last is None else self._refined(*self._last, rhs)

    _last = None

    def _refined(self, J, lu, rhs):
        scale = float(np.linalg.norm(rhs)) or 1.0
        x, last = lu.solve(rhs), np.inf
        for sweep in range(SADDLE_SWEEPS):
            r = rhs - J @ x
            norm = float(np.linalg.norm(r)) if np.all(np.isfinite(r)) else np.inf
            # done at the tolerance, or where refinement stalls at the matrix's round-off (the Bingham
            # cavity at Bn = 20, eps 1e-4 1/s: 2.5e-13; a pivoting LU of the same matrix: 2e-12)
            if norm <= SADDLE_RTOL * scale or (norm > 0.5 * last and norm <= SADDLE_ACCEPT * scale):
                self.sweeps = sweep
                return x
            if not np.isfinite(norm) or norm > last:
                break
            x, last = x + lu.solve(r), norm
        M = _spla.LinearOperator(J.shape, lu.solve)
        x, info = _spla.gmres(J, rhs, x0=x if np.all(np.isfinite(x)) else None, M=M, rtol=SADDLE_RTOL, atol=0.0,
                              restart=50, maxiter=20)
        if info != 0 or not np.all(np.isfinite(x)):
            raise NotConvergedError("saddle-point LU: refinement and GMRES did not reach the tolerance")
        self.sweeps = SADDLE_SWEEPS
        return x

    @staticmethod
    def _shift(J) -> np.ndarray:
        """``-SADDLE_SHIFT S_ii`` on each constraint row ``i``, ``S_ii = sum_j |J_ij| |J_ji| / |J_jj|`` over the
        other unknowns ``j``: the diagonal of the Schur complement with ``A`` by its diagonal, local, so that
        a rigid zone's large viscosity (a small Schur complement there) gets its own small shift (the
        Bingham cavity at Bn = 20: a shift from the median diagonal left refinement diverging)."""
        rows = constraint_rows(J)
        shift = np.zeros(J.shape[0])
        if rows.size == 0:
            return shift
        absJ = abs(_sp.csr_matrix(J))
        diag = np.abs(J.diagonal())
        inv = np.where(diag > 0, 1.0 / np.where(diag > 0, diag, 1.0), 0.0)
        schur = np.asarray((absJ[rows] @ _sp.diags(inv)).multiply(absJ[:, rows].T).sum(axis=1)).ravel()
        shift[rows] = -SADDLE_SHIFT * schur
        return shift
