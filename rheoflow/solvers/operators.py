"""Finite-volume operators of one field of a :class:`~rheoflow.problem.Problem`.

The momentum equation is ``div(w eta(|gd|, P) g) + w_f f = 0`` with ``g = grad q`` the gradient of
the unknown ``q`` and ``|gd| = s |g|``. In Cartesian coordinates ``q = u`` and ``w = w_f = s = 1``; in
cylindrical coordinates (azimuthal velocity, docs/physics.md section 11) ``q = omega = u/r``, the flux
weight is ``w = r^3``, the force weight ``w_f = r^2``, the mass weight ``r^3`` and the strain-rate
stretch ``s = r``. A scalar field of a law (a fluidity) is a plain scalar, with weight ``r`` in
cylindrical coordinates.

Cell-centred finite volumes on an orthogonal FiPy mesh (uniform or graded). With face unit normal
``n`` (pointing out of the face's first cell), area ``A`` and the face gradient ``g_f``:

- normal part ``n.g = (q_1 - q_0)/d_01`` (two-point, the same flux FiPy's DiffusionTerm uses), or
  ``(q_wall - q_0)/d_0f`` on a :class:`~rheoflow.problem.Wall` face, or 0 on the other boundary faces,
  whose flux is known (``Free``: 0; ``Traction``: ``A w tau / s``) or linear in the cell value
  (``Robin``: ``A w k (q_inf - q_0) / s``);
- tangential part: the distance-weighted average of the two cells' Green-Gauss gradients, projected on
  the face (zero on a wall, whose value is fixed along it);
- residual ``R_c = sum_f s_cf A_f w_f eta_f (n.g_f) + (boundary fluxes) + w_f f V_c``.

Every face gradient is affine in ``q``: ``g = G q + g_wall``. The derivative of the face flux by the
k-th gradient component, ``c_k = A w [eta n_k + (d eta/d|gd|) s (n.g) g_k / |g|]``, gives the full
(9-point in 2-D) Newton matrix ``J = sum_k D diag(c_k) G_k`` (:class:`FluxJacobian`, the one assembly
path of every linearisation): the cross terms that FiPy's tensor DiffusionTerm would treat
explicitly are inside it. Everything here is plain scipy.sparse built from FiPy's mesh connectivity.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..problem import Cylindrical, FieldSpec, Problem
from . import _fipy

_TINY = 1e-300


def _side_masks(mesh, names):
    """The faces of each side, as FiPy's ``facesLeft`` ... ``facesTop`` define them (face centre
    coordinate equal to its extreme), computed on the array: those properties take Python's ``min``
    element by element over a FiPy variable (a third of a 72 x 80 system's set-up)."""
    x = np.asarray(mesh.faceCenters.value, dtype=float).reshape(len(names), -1)
    return {f"{axis}_{end}": x[k] == (x[k].min() if end == "min" else x[k].max())
            for k, axis in enumerate(names) for end in ("min", "max")}


@dataclass(frozen=True)
class Metric:
    """Coordinate weights per face and per cell (all ones in Cartesian coordinates)."""

    flux: np.ndarray  # w on faces
    stretch_face: np.ndarray  # s on faces: |gd| = s |g|
    stretch_cell: np.ndarray
    force: np.ndarray  # w_f on cells
    mass: np.ndarray  # on cells
    scale_cell: np.ndarray  # u = scale q on cells
    scale_face: np.ndarray

    @classmethod
    def build(cls, problem: Problem, spec: FieldSpec, xf, xc) -> "Metric":
        nf, nc = xf.shape[1], xc.shape[1]
        one_f, one_c = np.ones(nf), np.ones(nc)
        if not isinstance(problem.coordinates, Cylindrical):
            return cls(one_f, one_f, one_c, one_c, one_c, one_c, one_f)
        r_f, r_c = np.abs(xf[0]), np.abs(xc[0])
        if not spec.velocity:  # a scalar field: div(r grad q) in the (r, z) plane
            return cls(r_f, one_f, one_c, r_c, r_c, one_c, one_f)
        return cls(r_f**3, r_f, r_c, r_c**2, r_c**3, r_c, r_f)


@dataclass
class Discretization:
    """The mesh and the sparse operators of one field of a :class:`Problem` (the velocity by default)."""

    problem: Problem
    spec: FieldSpec
    _mesh: object  # FiPy's mesh: not kept after the build (about 0.9 kB per cell); see :attr:`mesh`
    metric: Metric
    G: sp.csr_matrix  # (dim * n_faces, n_cells): face gradients, component-major
    g_wall: np.ndarray  # (dim, n_faces): the affine part from wall values
    D: sp.csr_matrix  # (n_cells, n_faces): signed face-to-cell sum
    normals: np.ndarray  # (dim, n_faces)
    areas: np.ndarray  # A w: face areas times the flux weight
    volumes: np.ndarray  # cell volumes (of the Cartesian (y, z) or (r, z) plane)
    face_pressure: np.ndarray
    cell_pressure: np.ndarray
    force: np.ndarray  # w_f f V_c plus the known boundary fluxes
    Gc: sp.csr_matrix  # (dim * n_cells, n_cells): cell (Green-Gauss) gradients
    gc_wall: np.ndarray
    dirichlet: np.ndarray  # face mask
    wall_value: np.ndarray  # q on Dirichlet faces
    Gn: sp.csr_matrix  # (n_faces, n_cells): normal face gradient
    gn_wall: np.ndarray
    Fv: sp.csr_matrix  # (n_faces, n_cells): face values, q_f = Fv q + fv_wall
    fv_wall: np.ndarray
    robin: np.ndarray  # per cell, the linear boundary flux coefficient: R += -robin * q

    @classmethod
    def build(cls, problem: Problem, spec: FieldSpec | None = None) -> "Discretization":
        spec = spec or problem.velocity
        mesh = _fipy.mesh_for(problem.axes)
        dim = problem.dimension
        names = [a.name for a in problem.axes]
        nc, nf = mesh.numberOfCells, mesh.numberOfFaces
        ids = mesh.faceCellIDs
        c0 = np.asarray(np.ma.filled(ids[0], -1), dtype=int)
        c1 = np.asarray(np.ma.filled(ids[1], -1), dtype=int)
        interior = c1 >= 0
        n = np.asarray(mesh.faceNormals, dtype=float).reshape(dim, nf)
        dist = np.asarray(mesh._cellDistances, dtype=float)
        xc = np.asarray(mesh.cellCenters.value, dtype=float).reshape(dim, nc)
        xf = np.asarray(mesh.faceCenters.value, dtype=float).reshape(dim, nf)
        vol = np.asarray(mesh.cellVolumes, dtype=float)
        metric = Metric.build(problem, spec, xf, xc)
        plain_area = np.asarray(mesh._faceAreas, dtype=float)
        area = plain_area * metric.flux
        coords_f = {name: xf[k] for k, name in enumerate(names)}
        coords_c = {name: xc[k] for k, name in enumerate(names)}

        dirichlet = np.zeros(nf, bool)
        value = np.zeros(nf)
        known_flux = np.zeros(nf)  # A w (flux density) / s on stress and Robin faces
        robin_face = np.zeros(nf)
        for side, mask in _side_masks(mesh, names).items():
            bc = spec.boundaries[side]
            if bc.kind == "dirichlet":
                dirichlet |= mask
                value[mask] = bc.evaluate(bc.value, coords_f, nf)[mask] / metric.scale_face[mask]
            elif bc.kind == "stress":
                known_flux[mask] = bc.evaluate(bc.value, coords_f, nf)[mask] / metric.stretch_face[mask]
            elif bc.kind == "robin":
                k = bc.evaluate(bc.coefficient, coords_f, nf)[mask] / metric.stretch_face[mask]
                robin_face[mask] = k * metric.scale_face[mask]  # flux k (u_inf - s_u q) / s
                known_flux[mask] = k * bc.evaluate(bc.value, coords_f, nf)[mask]
            elif bc.kind != "neumann":
                raise ValueError(f"boundary {side}: unknown kind {bc.kind!r}")

        f_int = np.flatnonzero(interior)
        f_dir = np.flatnonzero(dirichlet)
        f_neu = np.flatnonzero(~interior & ~dirichlet)
        # weight of cell 0 in the face value: the share of the distance on cell 1's side
        w0 = np.ones(nf)
        w0[f_int] = np.linalg.norm(xc[:, c1[f_int]] - xf[:, f_int], axis=0) / dist[f_int]

        # face values q_f = Fv q + fv_wall (for the Green-Gauss cell gradient)
        rows = np.concatenate([f_int, f_int, f_neu])
        cols = np.concatenate([c0[f_int], c1[f_int], c0[f_neu]])
        vals = np.concatenate([w0[f_int], 1 - w0[f_int], np.ones(len(f_neu))])
        Fv = sp.csr_matrix((vals, (rows, cols)), shape=(nf, nc))
        fv_wall = np.where(dirichlet, value, 0.0)

        # cell gradient: (1/V) sum_f s A n q_f (plain areas: a geometric gradient)
        D = sp.csr_matrix((np.concatenate([np.ones(nf), -np.ones(len(f_int))]),
                           (np.concatenate([c0, c1[f_int]]), np.concatenate([np.arange(nf), f_int]))),
                          shape=(nc, nf))
        Gc_blocks, gc_wall = [], []
        for k in range(dim):
            S = sp.csr_matrix(D @ sp.diags(plain_area * n[k]) / vol[:, None])
            Gc_blocks.append(S @ Fv)
            gc_wall.append(S @ fv_wall)
        Gc = sp.vstack(Gc_blocks).tocsr()
        gc_wall = np.array(gc_wall)

        # normal face gradient
        rows = np.concatenate([f_int, f_int, f_dir])
        cols = np.concatenate([c1[f_int], c0[f_int], c0[f_dir]])
        vals = np.concatenate([1 / dist[f_int], -1 / dist[f_int], -1 / dist[f_dir]])
        Gn = sp.csr_matrix((vals, (rows, cols)), shape=(nf, nc))
        gn_wall = np.where(dirichlet, value, 0.0) / dist

        # tangential part: average of the neighbouring cell gradients, projected off the normal
        cell_grad = [Fv @ Gc_blocks[k] for k in range(dim)]  # Fv is the same distance-weighted average
        cell_wall = [Fv @ gc_wall[k] for k in range(dim)]
        G_blocks, g_wall = [], []
        for k in range(dim):
            block = sp.diags(n[k]) @ Gn
            wall = n[k] * gn_wall
            for j in range(dim):
                proj = (1.0 if j == k else 0.0) - n[k] * n[j]
                if np.any(proj):
                    block = block + sp.diags(proj) @ cell_grad[j]
                    wall = wall + proj * cell_wall[j]
            G_blocks.append(block)
            g_wall.append(wall)
        G = sp.vstack(G_blocks).tocsr()
        g_wall = np.array(g_wall)

        robin_cell = np.abs(D) @ (area * robin_face)
        force = (problem.body_force * metric.force * vol if spec.velocity else np.zeros(nc)) \
            + D @ (area * known_flux)
        return cls(problem, spec, None, metric, G, g_wall, D, n, area, vol,
                   np.asarray(problem.pressure(coords_f), float) * np.ones(nf),
                   np.asarray(problem.pressure(coords_c), float) * np.ones(nc),
                   force, Gc, gc_wall, dirichlet, value, Gn, gn_wall, Fv, fv_wall, robin_cell)

    # -- geometry of the operators ---------------------------------------------------------------

    @property
    def mesh(self):
        """FiPy's mesh of this grid (for FiPy's own terms: the Picard baseline), rebuilt when first asked:
        the operators above hold everything the Newton core needs, and a 1000 x 1000 heap would keep
        about 450 MB of mesh arrays alive through the whole solve for nothing."""
        if self._mesh is None:
            self._mesh = _fipy.mesh_for(self.problem.axes)
        return self._mesh

    @property
    def dim(self) -> int:
        return self.normals.shape[0]

    @property
    def n_faces(self) -> int:
        return self.normals.shape[1]

    @property
    def n_cells(self) -> int:
        return len(self.volumes)

    @property
    def has_robin(self) -> bool:
        return bool(self.robin.any())

    @property
    def mass(self) -> np.ndarray:
        """Per cell, the factor of ``rho dq/dt`` in the cell integral (the lumped mass over rho)."""
        return self.volumes * self.metric.mass

    @property
    def flux_jacobian(self) -> "FluxJacobian":
        if "_flux_jacobian" not in self.__dict__:
            self.__dict__["_flux_jacobian"] = FluxJacobian(self)
        return self.__dict__["_flux_jacobian"]

    @property
    def normal_jacobian(self) -> "FluxJacobian":
        """``D diag(c) Gn``: the 5-point Jacobian of a flux that depends on the normal gradient alone."""
        if "_normal_jacobian" not in self.__dict__:
            self.__dict__["_normal_jacobian"] = FluxJacobian(self, [self.Gn])
        return self.__dict__["_normal_jacobian"]

    def to_velocity(self, q):
        """The physical field from the unknown (``u = r omega`` in cylindrical coordinates)."""
        return q * self.metric.scale_cell

    def from_velocity(self, u):
        return np.asarray(u, float) / self.metric.scale_cell

    # -- fields on faces and cells ---------------------------------------------------------------

    def face_gradient(self, q):
        return (self.G @ q).reshape(self.dim, self.n_faces) + self.g_wall

    def face_values(self, q):
        return self.Fv @ q + self.fv_wall

    def cell_gradient(self, q):
        return (self.Gc @ q).reshape(self.dim, -1) + self.gc_wall

    def cell_shear_rate(self, q):
        return self.metric.stretch_cell * np.linalg.norm(self.cell_gradient(q), axis=0)

    def cell_shear_rate_jacobian(self, q) -> sp.csr_matrix:
        """d |gd_c| / d q: the derivative of :meth:`cell_shear_rate` (zero where the gradient vanishes)."""
        g = self.cell_gradient(q)
        mag = np.linalg.norm(g, axis=0)
        unit = self.metric.stretch_cell * g / np.maximum(mag, _TINY)
        nc = self.n_cells
        return sum(sp.diags(unit[k]) @ self.Gc[k * nc:(k + 1) * nc] for k in range(self.dim)).tocsr()

    def face_shear_rate(self, q):
        return self.metric.stretch_face * np.linalg.norm(self.face_gradient(q), axis=0)

    # -- the momentum residual and its Jacobian ---------------------------------------------------

    def _viscosity(self, mag, rheology, face_fields, derivatives=False):
        """Face viscosity at the face shear rate ``mag``; with ``derivatives`` also d eta/d|gd| and
        ``{field: d eta/d face value}`` (a local law: no fields)."""
        if face_fields:
            eta, deta, by_field = rheology.coupled_viscosity(mag, self.face_pressure, face_fields)
            return (eta, deta, by_field) if derivatives else eta
        eta = rheology.viscosity(mag, self.face_pressure)
        return (eta, rheology.viscosity_derivative(mag, self.face_pressure), {}) if derivatives else eta

    def face_viscosity(self, q, rheology, face_fields=None):
        return self._viscosity(self.face_shear_rate(q), rheology, face_fields)

    def residual(self, q, rheology, face_fields=None):
        g = self.face_gradient(q)
        eta = self._viscosity(self.metric.stretch_face * np.linalg.norm(g, axis=0), rheology, face_fields)
        R = self.D @ (self.areas * eta * np.einsum("kf,kf->f", self.normals, g)) + self.force
        return R - self.robin * q if self.has_robin else R

    def residual_and_jacobian(self, q, rheology, face_fields=None):
        """Residual and exact Jacobian by ``q``; with extra fields also ``{name: d flux/d face value}``
        times the face normal gradient (for :class:`rheoflow.solvers.system.System`).

        The Jacobian's face coefficients are ``c_k = A w [eta n_k + deta s (n.g) g_k / |g|]``,
        d flux / d g_k."""
        g = self.face_gradient(q)
        norm = np.linalg.norm(g, axis=0)
        eta, deta, by_field = self._viscosity(self.metric.stretch_face * norm, rheology, face_fields, True)
        gn = np.einsum("kf,kf->f", self.normals, g)
        R = self.D @ (self.areas * eta * gn) + self.force
        along = self.areas * deta * self.metric.stretch_face * gn / np.maximum(norm, _TINY)
        if face_fields and not np.any(along):
            # a coupled law whose viscosity does not depend on |gd| at fixed fields (a fluidity): the
            # tangential terms vanish and sum_k n_k G_k = Gn, so J is the 5-point D diag(A eta) Gn
            # exactly; the 9-point pattern's stored zeros would cost SuperLU's ordering its quality
            # (heap 36 x 80 coupled NGF: 4.4e5 -> 3.1e5 nonzeros in L + U, 12.7 -> 7.2 ms)
            J = self.normal_jacobian.assemble([self.areas * eta])
        else:
            J = self.flux_jacobian.assemble(self.areas * eta * self.normals + along * g)
        if self.has_robin:
            R = R - self.robin * q
            J = (J - sp.diags(self.robin)).tocsc()
        if face_fields:
            return R, J, {name: self.areas * gn * d for name, d in by_field.items()}
        return R, J

    def diffusion(self):
        """``(L, l)`` with ``sum_f A w (n.grad q) = L q + l`` per cell: the linear operator of a scalar
        field's Laplacian (for a law's field equation) and the contribution of its wall values."""
        L = (self.D @ sp.diags(self.areas) @ self.Gn).tocsr()
        return L - sp.diags(self.robin), self.D @ (self.areas * self.gn_wall) + self.force

    def residual_floor(self, q, rheology, face_fields=None) -> float:
        """|R|_2 that round-off alone can produce at ``q``: each face flux carries the error of its
        difference ``(q_1 - q_0)/d``, about ``eps_mach (|q_0| + |q_1|)/d`` times ``A eta``. Where a
        rigid plug moves (huge regularised viscosity, velocity far from zero) this floor lies well
        above a tight tolerance, and no iteration can go below it."""
        eta = self.face_viscosity(q, rheology, face_fields)
        spread = abs(self.Gn) @ np.abs(q) + np.abs(self.gn_wall)
        return float(np.finfo(float).eps * np.linalg.norm(abs(self.D) @ (self.areas * eta * spread)))


class FluxJacobian:
    """``J = sum_k D diag(c_k) G_k`` for face coefficients ``c`` (dim, n_faces), ``c_k`` the
    derivative of the face flux by the k-th component of the face gradient.

    The sparsity pattern is fixed by the mesh, so it is built once per grid (from the structure of
    ``D G``, without sorting all entries); each assembly is then two sparse mat-vecs into the CSC
    data array instead of a chain of sparse products. ``blocks`` replaces the ``G_k`` by other
    (n_faces, n_cells) operators and ``left`` the face-to-cell sum ``D`` by another (rows, n_faces)
    one: the same assembly of any ``sum_k left diag(c_k) blocks_k`` (the normal part ``D diag(c) Gn``
    alone, a coupled block ``D diag(c) Fv``, a row-weighted ``sum_k diag(c_k) B_k``)."""

    def __init__(self, disc: Discretization, blocks=None, left=None):
        nf, nc = disc.n_faces, disc.n_cells
        if blocks is None:
            blocks = [disc.G[k * nf:(k + 1) * nf].tocsr() for k in range(disc.dim)]
        blocks = [sp.csr_matrix(B) for B in blocks]
        left = disc.D if left is None else sp.csr_matrix(left)
        nf, nc = blocks[0].shape[0], blocks[0].shape[1]
        nr = left.shape[0]
        # The pattern is the structure of D (G_0 + G_1): a sparse product of the patterns alone (all
        # entries one, so nothing cancels), sorted column by column, instead of np.unique over every
        # (row, column) pair (1.2 s of a 288 x 320 heap's 15 s, once per grid).
        ones = lambda M: sp.csr_matrix((np.ones(M.nnz), M.indices, M.indptr), shape=M.shape)  # noqa: E731
        structure = (ones(left) @ sum(ones(Gk) for Gk in blocks)).tocsc()
        structure.sort_indices()
        self.indices = structure.indices.astype(np.int32)
        self.indptr = structure.indptr.astype(np.int32)
        self.shape = (nr, nc)
        # int64: the (column, row) keys j * nr + i overflow int32 beyond about 46,000 cells
        pattern = np.repeat(np.arange(nc, dtype=np.int64), np.diff(self.indptr)) * nr + self.indices
        del structure
        Dc = left.tocoo()
        self.maps = []
        for Gk in blocks:  # one block at a time: the temporaries of one are freed before the next
            counts = np.diff(Gk.indptr)[Dc.col]
            which = np.repeat(np.arange(Dc.nnz), counts)
            at = Gk.indptr[Dc.col][which] + np.arange(len(which)) - (np.cumsum(counts) - counts)[which]
            position = np.searchsorted(pattern, Gk.indices[at].astype(np.int64) * nr + Dc.row[which])
            self.maps.append(sp.csr_matrix((Dc.data[which] * Gk.data[at], (position, Dc.col[which])),
                                           shape=(len(pattern), nf)))
            del counts, which, at, position

    def assemble(self, c) -> sp.csc_matrix:
        data = sum(m @ ck for m, ck in zip(self.maps, c))
        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)
