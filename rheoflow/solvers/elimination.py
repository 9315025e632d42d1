"""Nonlinear elimination of the residual's support: local Newton steps where the residual lives.

On the heap's finer grids of a sequence (:mod:`rheoflow.solvers.sequencing`) the residual after the
first Newton step lies almost wholly (99 % of ``|R|^2``) in the 1-2 % of cells along the yield surfaces,
where the regularised law switches between its rigid and its flowing branch; each global Newton step
then lowers it by a factor of only 3 or so (cells crossing the regularisation scale), and each costs a
factorisation of the whole grid. Nonlinear elimination (Lanzkron, Rose & Wilkes, SIAM J. Sci. Comput.
17, 1996; Cai & Li, SIAM J. Sci. Comput. 33, 746 (2011)) solves those cells' equations first, with the
rest of the grid held fixed, by Newton steps on the small subproblem, and only then takes the global
step: the global iteration then sees a function without the local switches.

Each global step of a level after its first (``Newton.step``) starts with :meth:`LocalElimination.run`:

- ``S``: the fewest cells that carry ``SHARE`` of ``|R|^2``, grown by ``LAYERS`` rings of the
  Jacobian's stencil; skipped where they are more than ``MAX_FRACTION`` of the grid (the residual is
  not local).
- a patch of the discretisation (:class:`Patch`): the rows whose residual a change of ``u`` on ``S``
  can change (the cells of the faces whose gradient stencil reaches ``S``), all their faces, and the
  cells those faces' stencils read. Its residual equals the grid's on those rows, so the grid's
  residual norm after a local step is known from the patch alone.
- up to ``ITERATIONS`` Newton steps on ``u_S`` with the patch's primal-dual Jacobian restricted to
  ``S`` (SuperLU of a few thousand unknowns), each line-searched on the grid's residual norm
  (monotone), the dual variable of the patch's faces moved with it; stopped once the residual is
  below ``GOAL`` times its value at the start.

The answer is unchanged: the global Newton iteration still converges to ``rtol`` on the whole grid;
only its path differs (docs/numerics.md, "Grid sequencing"; measured in docs/performance.md).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp

from .operators import Discretization
from .primal_dual import PrimalDual

FROM = 40_000  # cells: below, a global step (banded LU) costs as little as the local ones
SHARE = 0.99  # of |R|^2 the selected cells carry
LAYERS = 2  # rings of the 9-point stencil around them
MAX_FRACTION = 0.05  # of the grid's cells: beyond it the residual is not local, no elimination
ITERATIONS = 5  # local Newton steps per global step
GOAL = 0.1  # local steps stop once the residual is below this fraction of its value at the start


class Patch:
    """The operators of a :class:`~rheoflow.solvers.operators.Discretization` restricted to the faces
    ``faces``, the rows ``rows`` and the unknowns ``cols`` (index arrays into the grid's faces and
    cells): what :class:`~rheoflow.solvers.primal_dual.PrimalDual` and the residual read of a
    discretisation, whose own methods compute on them."""

    has_robin = False
    face_gradient = Discretization.face_gradient
    flux_jacobian = Discretization.flux_jacobian
    residual = Discretization.residual
    _viscosity = Discretization._viscosity

    def __init__(self, disc, faces, rows, cols):
        nf, dim = disc.n_faces, disc.dim
        stacked = np.concatenate([faces + k * nf for k in range(dim)])
        self.G = disc.G[stacked][:, cols].tocsr()
        self.g_wall = disc.g_wall[:, faces]
        self.D = disc.D[rows][:, faces].tocsr()
        self.normals = disc.normals[:, faces]
        self.areas = disc.areas[faces]
        self.face_pressure = disc.face_pressure[faces]
        self.force = disc.force[rows]
        self.metric = SimpleNamespace(stretch_face=disc.metric.stretch_face[faces])
        self.dim, self.n_faces, self.n_cells = dim, len(faces), len(cols)


class LocalElimination:
    """Local Newton steps on the support of the residual before a global step (module docstring), for
    a single-field Cartesian system with the primal-dual linearisation."""

    @staticmethod
    def unsupported(system, linearization) -> str | None:
        """Why local steps cannot run on ``system`` with ``linearization`` (None if they can)."""
        if not isinstance(linearization, PrimalDual):
            return "it moves the primal-dual Newton's dual variable (solver.linearization: primal_dual)"
        if system.coupled:
            return "it takes single-field systems (this law adds fields of its own)"
        if system.momentum.has_robin or system.problem.coordinates.name != "cartesian":
            return "it takes Cartesian grids without Robin sides"
        return None

    @staticmethod
    def applies(system, linearization, setting="auto") -> bool:
        """``solver.elimination``: true where it can run, auto where it can and pays (at least
        :data:`FROM` cells), false never."""
        if setting is False or LocalElimination.unsupported(system, linearization):
            return False
        return setting is True or system.momentum.n_cells >= FROM

    def __init__(self, system, linearization):
        d = system.momentum
        self.disc, self.linearization = d, linearization
        # boolean patterns on the operators' own index arrays: no copy of them, and a boolean mat-vec
        # is not upcast (heap 1000 x 1000: float patterns and their transposes took 290 MiB more peak)
        pattern = lambda M: sp.csr_matrix((np.ones(M.nnz, bool), M.indices, M.indptr), shape=M.shape)  # noqa: E731
        self.gradient = pattern(d.G)  # (dim faces, cells): the cells each face gradient component reads
        self.bounds = pattern(d.D)  # (cells, faces): each cell's faces
        self.iterations = 0  # local Newton steps taken, all global steps

    def _faces_reading(self, cells: np.ndarray) -> np.ndarray:
        """The faces whose gradient reads a cell of the mask ``cells``."""
        return (self.gradient @ cells).reshape(self.disc.dim, -1).any(axis=0)

    def _rows_of(self, faces: np.ndarray) -> np.ndarray:
        """The cells bounded by a face of the mask ``faces``."""
        return self.bounds @ faces

    def _grow(self, mask):
        """The cells whose residual a change on ``mask`` changes (one ring of the Jacobian's pattern)."""
        return mask | self._rows_of(self._faces_reading(mask))

    def select(self, R) -> np.ndarray | None:
        """The cells ``S`` of the residual's support, or None where the residual is not local."""
        a2 = R * R
        total = a2.sum()
        if not total > 0:
            return None
        order = np.argsort(a2)[::-1]
        k = int(np.searchsorted(np.cumsum(a2[order]), SHARE * total)) + 1
        if k > MAX_FRACTION * len(R):
            return None
        mask = np.zeros(len(R), bool)
        mask[order[:k]] = True
        for _ in range(LAYERS):
            mask = self._grow(mask)
        if mask.sum() > MAX_FRACTION * len(R):
            return None
        return np.flatnonzero(mask)

    def run(self, newton, x, law):
        """Local Newton steps on the residual's support of ``newton``'s current state at ``x``;
        returns the new ``x`` and leaves ``newton.R``, ``newton.J`` at it (unchanged if no step was
        taken)."""
        import scipy.sparse.linalg as spla

        S = self.select(newton.R) if self.linearization.w is not None else None
        if S is None:
            return x
        in_S = np.zeros(len(x), bool)
        in_S[S] = True
        # the rows whose residual a change on S can change: the cells of the faces whose gradient reads S;
        # the patch holds all their faces (so that its residual is the grid's on them) and what those read
        row_mask = self._rows_of(self._faces_reading(in_S))
        rows = np.flatnonzero(row_mask)
        face_mask = self.bounds.T @ row_mask
        faces = np.flatnonzero(face_mask)
        cols = np.union1d(np.flatnonzero(self.gradient.T @ np.tile(face_mask, self.disc.dim)), S)
        patch = Patch(self.disc, faces, rows, cols)
        row_S, col_S = np.searchsorted(rows, S), np.searchsorted(cols, S)
        local = PrimalDual(patch)
        local.w = self.linearization.w[:, faces].copy()
        r_all = float(np.linalg.norm(newton.R))
        outside = max(r_all**2 - float(np.sum(newton.R[rows] ** 2)), 0.0)
        start, r, u, taken = r_all, r_all, x[cols].copy(), 0
        for _ in range(ITERATIONS):
            R, J = local.residual_and_jacobian(u, law)
            try:
                du_S = spla.splu(J[row_S][:, col_S].tocsc()).solve(-R[row_S])
            except RuntimeError:  # a singular local block: leave it to the global step
                break
            du = np.zeros(len(cols))
            du[col_S] = du_S
            alpha = 1.0
            while alpha >= 1e-3:
                trial = u + alpha * du
                r_trial = float(np.sqrt(outside + np.sum(patch.residual(trial, law) ** 2)))
                if r_trial < r:
                    break
                alpha *= 0.5
            else:
                break
            local.accept(du, alpha)
            u, r, taken = trial, r_trial, taken + 1
            if r <= GOAL * start:
                break
        if not taken:
            return x
        self.iterations += taken
        x = x.copy()
        x[cols] = u
        if local.w is not None:  # None: a cut local step restarted it (PrimalDual.accept); the grid's stays
            self.linearization.w[:, faces] = local.w
        newton.relinearize(x, law)
        return x
