"""The discrete system of a problem: every unknown field, the coupled residual and its block Jacobian.

The unknown vector stacks the fields of :attr:`Problem.fields` in order, the velocity (its unknown
``q``: ``u``, or ``omega = u/r`` in cylindrical coordinates) first. The momentum rows are the
finite-volume residual of :mod:`rheoflow.solvers.operators`; a law with an extra field contributes that
field's :class:`FieldEquation` (built from the law's solver-free declaration by :func:`discretised`;
:mod:`rheoflow.solvers.field_equation`), and the viscosity may depend on the extra fields' face values
(:meth:`Rheology.coupled_viscosity`). The Jacobian is assembled block by block,

    J = [[J_uu, J_ug], [J_gu, J_gg]],   J_ug = D diag(A (n.g) d eta/d g_f) Fv_g,

assembled into a CSC pattern laid out once per system (:class:`BlockLayout`; the blocks themselves into
fixed patterns through :class:`~rheoflow.solvers.operators.FluxJacobian`), and the rows of each extra
equation are scaled by ``|R_u(0)| / scale_g`` (:meth:`FieldEquation.scale`,
fixed at the starting state) so that one relative residual
``|R|_2 / |R(0)|_2`` measures convergence of the whole system (a row scaling leaves Newton's steps
unchanged). With a single field the system is exactly the momentum discretisation.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from ..problem import Problem
from ..rheology.fields import FluidityField
from .field_equation import FieldEquation
from .fluidity import FluidityEquation
from .linear import same_pattern
from .discrete import DiscreteSystem
from .operators import Discretization
from .results import system_fields

FALL = 1e-3  # the largest relative fall of a positive field in one Newton step (System.advance)


def discretised(declared, problem: Problem) -> FieldEquation:
    """The discrete equation of a field a law declares (:meth:`Rheology.extra_fields`): a
    :class:`FieldEquation` as given (a plugin's own discretisation), else the one this core builds for
    the declaration's kind (:data:`DISCRETISATIONS`). Any other object: a TypeError naming it."""
    if isinstance(declared, FieldEquation):
        return declared
    for kind, build in DISCRETISATIONS.items():
        if isinstance(declared, kind):
            return build(declared, problem)
    raise TypeError(f"{problem.rheology.name} declares a field of kind {type(declared).__name__}, which no "
                    f"discretisation of rheoflow.solvers builds (known: "
                    f"{', '.join(k.__name__ for k in DISCRETISATIONS)}, or a FieldEquation)")


DISCRETISATIONS = {FluidityField: FluidityEquation}
"""Declared field kind (:mod:`rheoflow.rheology.fields`) -> its discrete equation ``(declared, problem)``."""


class System(DiscreteSystem):
    """All unknowns of a :class:`Problem` on one mesh: the residual and Jacobian of the whole."""

    def __init__(self, problem: Problem):
        from . import _fipy

        self.problem = problem
        with _fipy.shared_meshes():  # one FiPy mesh for every field (its geometry computed once)
            self.momentum = Discretization.build(problem)
            self.equations = tuple(discretised(declared, problem) for declared in problem.equations)
            self.discs = {"u": self.momentum}
            for eq in self.equations:
                self.discs[eq.spec.name] = eq.discretization(problem)
        self.names = list(self.discs)
        self.n_cells = self.momentum.n_cells
        self.row_scale = {}
        self._couplings = {}
        self._layout = None  # BlockLayout of the coupled Jacobian
        self._start = None  # initial(None, law)

    def primal_dual(self):
        """The primal-dual Newton linearisation on this discretisation (the yield stress a dual face
        variable of the momentum rows, :class:`~rheoflow.solvers.primal_dual.PrimalDual`)."""
        from .primal_dual import PrimalDual

        return PrimalDual(self.momentum)

    # -- the unknown vector ------------------------------------------------------------------------

    @property
    def coupled(self) -> bool:
        return bool(self.equations)

    @property
    def size(self) -> int:
        return self.n_cells * len(self.names)

    @property
    def mass(self) -> np.ndarray:
        """The lumped mass over rho per unknown: the velocity's, zero for the (quasi-static) extra fields."""
        return np.concatenate([self.momentum.mass] + [np.zeros(self.n_cells)] * len(self.equations))

    def split(self, x) -> dict:
        n = self.n_cells
        return {name: x[k * n:(k + 1) * n] for k, name in enumerate(self.names)}

    def join(self, state: dict) -> np.ndarray:
        return np.concatenate([np.asarray(state[name], float) for name in self.names])

    def initial(self, q0: np.ndarray | None, law, fields: dict | None = None) -> np.ndarray:
        """Velocity unknown ``q0`` (zero if None), then each extra field: its value in ``fields`` (FiPy
        order, e.g. a nearby converged answer's), else its equation's own start (which depends on the
        system and the state alone: the one from rest is computed once)."""
        if q0 is None and self._start is not None:
            return self._start.copy()
        state = {"u": np.zeros(self.n_cells) if q0 is None else np.asarray(q0, float)}
        for eq in self.equations:
            given = (fields or {}).get(eq.spec.name)
            state[eq.spec.name] = np.array(given, float) if given is not None else eq.initial(self, state)
        x = self.join(state)
        if q0 is None:
            self._start = x.copy()
        return x

    def rest(self, law) -> np.ndarray:
        """The starting state with the velocity at rest (the reference of relative residuals)."""
        state = self.split(self.initial(None, law))
        state["u"] = np.zeros(self.n_cells)  # an equation's start may have replaced the zero velocity
        return self.join(state)

    def advance(self, x, dx, alpha) -> np.ndarray:
        """``x + alpha dx``, except that a positive field falls to no less than ``FALL`` times its value
        in one step (a bound-constrained Newton step, pure Newton wherever the step is smaller): in a
        static zone the fluidity's Newton step aims at zero (the equations are homogeneous of degree
        one there until the regularisation scale is reached) and must be stopped short of it."""
        trial = x + alpha * dx
        n = self.n_cells
        for k, name in enumerate(self.names):
            if self.discs[name].spec.positive:
                q = x[k * n:(k + 1) * n]
                part = trial[k * n:(k + 1) * n]
                np.copyto(part, FALL * q, where=(q > 0) & (part < FALL * q))
        return trial

    def face_fields(self, state: dict) -> dict:
        return {name: self.discs[name].face_values(state[name]) for name in self.names[1:]}

    # -- residual and Jacobian ----------------------------------------------------------------------

    def _scales(self, state, law):
        if not self.row_scale and self.coupled:
            ref = max(np.linalg.norm(self.momentum.residual(np.zeros(self.n_cells), law,
                                                            self.face_fields(state))), 1e-300)
            self.row_scale = {eq.spec.name: ref / eq.scale(self, state, law) for eq in self.equations}
        return self.row_scale

    def residual(self, x, law) -> np.ndarray:
        if not self.coupled:
            return self.momentum.residual(x, law)
        state = self.split(x)
        scales = self._scales(state, law)
        parts = [self.momentum.residual(state["u"], law, self.face_fields(state))]
        parts += [scales[eq.spec.name] * eq.residual(self, state, law) for eq in self.equations]
        return np.concatenate(parts)

    def residual_and_jacobian(self, x, law):
        if not self.coupled:
            return self.momentum.residual_and_jacobian(x, law)
        state = self.split(x)
        scales = self._scales(state, law)
        faces = self.face_fields(state)
        R_u, J_uu, by_field = self.momentum.residual_and_jacobian(state["u"], law, faces)
        rows = [[J_uu] + [self._coupling(name).assemble([by_field[name]]) if name in by_field else None
                          for name in self.names[1:]]]
        residuals = [R_u]
        for eq in self.equations:
            R, blocks = eq.residual_and_jacobian(self, state, law)
            s = scales[eq.spec.name]
            residuals.append(s * R)
            rows.append([blocks[name] * s if name in blocks else None for name in self.names])
        rows = [[None if B is None else _compressed(B) for B in row] for row in rows]
        if self._layout is None or not self._layout.fits(rows):
            self._layout = BlockLayout(rows)
        return np.concatenate(residuals), self._layout.assemble(rows)

    def _coupling(self, name):
        """``D diag(c) Fv_name``: the momentum rows' block by an extra field, whose face values enter
        the viscosity (assembled into a pattern built once per system)."""
        if name not in self._couplings:
            from .operators import FluxJacobian

            self._couplings[name] = FluxJacobian(self.momentum, [self.discs[name].Fv])
        return self._couplings[name]

    def residual_floor(self, x, law) -> float:
        if not self.coupled:
            return self.momentum.residual_floor(x, law)
        state = self.split(x)
        return self.momentum.residual_floor(state["u"], law, self.face_fields(state))

    def fields(self, x) -> dict:
        """Every cell field of the solved unknowns ``x`` (:func:`~rheoflow.solvers.results.system_fields`)."""
        return system_fields(self, x)

    def reference_norm(self, law) -> float:
        """|R(0)|_2 of the momentum rows: the driving forces, the scale of every relative residual.
        NaN where forces that are not zero have a norm that underflows (cells so small that the
        squares of their forces fall below the smallest double, e.g. a layer 1e-300 m deep): no
        residual can be measured against it, so no level may be called converged."""
        state = self.split(self.rest(law))
        face = self.face_fields(state) if self.coupled else None
        forces = self.momentum.residual(state["u"], law, face)
        norm = np.linalg.norm(forces)
        if norm == 0 and np.any(forces):
            return math.nan
        return max(norm, 1e-300)


class BlockLayout:
    """The CSC pattern of a block matrix (``sp.bmat`` of ``rows``, blocks in CSR or CSC with
    canonical indices: :func:`_compressed`) and where each block's stored
    entries go in it, built once for the blocks' patterns: a Newton iteration keeps its blocks'
    patterns, and each later assembly is one gather per block into the data array instead of
    ``sp.bmat``'s sort (a changed pattern, e.g. entries a sparse product dropped as zeros, builds a
    new layout: same matrix)."""

    def __init__(self, rows):
        shapes = [next(B.shape for B in row if B is not None) for row in rows]
        offsets_r = np.concatenate(([0], np.cumsum([s[0] for s in shapes])))
        widths = [next(row[j].shape[1] for row in rows if row[j] is not None) for j in range(len(rows[0]))]
        offsets_c = np.concatenate(([0], np.cumsum(widths)))
        self.shape = (int(offsets_r[-1]), int(offsets_c[-1]))
        keys, self.blocks = [], []
        for i, row in enumerate(rows):
            for j, B in enumerate(row):
                if B is None:
                    continue
                fmt = B.format
                major = np.repeat(np.arange(len(B.indptr) - 1, dtype=np.int64), np.diff(B.indptr))
                r, c = (major, B.indices) if fmt == "csr" else (B.indices, major)
                keys.append((c + offsets_c[j]) * self.shape[0] + (r + offsets_r[i]))
                self.blocks.append((i, j, fmt, B.indices.copy(), B.indptr.copy()))
        keys = np.concatenate(keys)
        order = np.argsort(keys, kind="stable")
        sorted_keys = keys[order]
        self.indices = (sorted_keys % self.shape[0]).astype(np.int32)
        counts = np.bincount(sorted_keys // self.shape[0], minlength=self.shape[1])
        self.indptr = np.concatenate(([0], np.cumsum(counts))).astype(np.int32)
        where = np.empty(len(keys), dtype=np.int64)
        where[order] = np.arange(len(keys))  # entry k of the concatenated blocks -> its place
        self.where = np.split(where, np.cumsum([len(b[3]) for b in self.blocks])[:-1])  # per block
        self.nnz = len(keys)

    def fits(self, rows) -> bool:
        for i, j, fmt, indices, indptr in self.blocks:
            B = rows[i][j]
            if B is None or B.format != fmt or not same_pattern(B, indices, indptr):
                return False
        return sum(B is not None for row in rows for B in row) == len(self.blocks)

    def assemble(self, rows) -> sp.csc_matrix:
        data = np.empty(self.nnz)
        for (i, j, *_), where in zip(self.blocks, self.where):
            data[where] = rows[i][j].data
        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)


def _compressed(B):
    """``B`` in CSR or CSC (as given if it is one) with canonical (sorted, unique) indices."""
    if B.format not in ("csr", "csc"):
        B = B.tocsr()
    if not B.has_canonical_format:
        B.sum_duplicates()
    return B
