"""Finite-volume operators of the reduced problem ``div(eta(|g|, P) g) + f = 0``, ``g = grad u``.

Cell-centred finite volumes on an orthogonal FiPy mesh (uniform or graded). With face unit normal
``n`` (pointing out of the face's first cell), area ``A`` and the face gradient ``g_f``:

- normal part ``n.g = (u_1 - u_0)/d_01`` (two-point, the same flux FiPy's DiffusionTerm uses), or
  ``(u_wall - u_0)/d_0f`` on a Dirichlet face, or 0 on a zero-flux face (a ``stress`` face, kind of
  ``Boundary("stress", tau)``, is zero-flux plus its known traction flux ``A tau`` in the force);
- tangential part: the distance-weighted average of the two cells' Green-Gauss gradients, projected on
  the face (zero on a wall, whose value is constant along it);
- residual ``R_c = sum_f s_cf A_f eta(|g_f|, P_f) (n.g_f) + f V_c``, ``s_cf = +1`` on the first cell.

Every face gradient is affine in ``u``: ``g = G u + g_wall``. The exact Jacobian of the flux,
``A [eta n + (d eta/d|g|) (n.g) g / |g|]`` per face, times ``G``, gives the full (9-point in 2-D)
Newton matrix ``J = D M G``: the cross terms that FiPy's tensor DiffusionTerm would treat explicitly
are inside it. Everything here is plain scipy.sparse built from FiPy's mesh connectivity.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..geometry.base import Problem
from . import _fipy

_TINY = 1e-300


def _side_masks(mesh, dim):
    names = [("facesLeft", "facesRight"), ("facesBottom", "facesTop")]
    return {f"{axis}_{end}": np.asarray(getattr(mesh, names[k][j]).value, dtype=bool)
            for k, axis in enumerate(dim) for j, end in enumerate(("min", "max"))}


@dataclass
class Discretization:
    """The mesh and the sparse operators of one :class:`Problem`."""

    problem: Problem
    mesh: object
    G: sp.csr_matrix  # (dim * n_faces, n_cells): face gradients, component-major
    g_wall: np.ndarray  # (dim, n_faces): the affine part from wall velocities
    D: sp.csr_matrix  # (n_cells, n_faces): signed face-to-cell sum
    normals: np.ndarray  # (dim, n_faces)
    areas: np.ndarray
    volumes: np.ndarray
    face_pressure: np.ndarray
    cell_pressure: np.ndarray
    force: np.ndarray  # f V_c
    Gc: sp.csr_matrix  # (dim * n_cells, n_cells): cell (Green-Gauss) gradients
    gc_wall: np.ndarray
    dirichlet: np.ndarray  # face mask
    wall_value: np.ndarray  # u on Dirichlet faces
    Gn: sp.csr_matrix  # (n_faces, n_cells): normal face gradient
    gn_wall: np.ndarray

    @classmethod
    def build(cls, problem: Problem) -> "Discretization":
        mesh = _fipy.mesh_for(problem.axes)
        dim = problem.dimension
        names = [a.name for a in problem.axes]
        nc, nf = mesh.numberOfCells, mesh.numberOfFaces
        ids = mesh.faceCellIDs
        c0 = np.asarray(np.ma.filled(ids[0], -1), dtype=int)
        c1 = np.asarray(np.ma.filled(ids[1], -1), dtype=int)
        interior = c1 >= 0
        n = np.asarray(mesh.faceNormals, dtype=float).reshape(dim, nf)
        area = np.asarray(mesh._faceAreas, dtype=float)
        dist = np.asarray(mesh._cellDistances, dtype=float)
        xc = np.asarray(mesh.cellCenters.value, dtype=float).reshape(dim, nc)
        xf = np.asarray(mesh.faceCenters.value, dtype=float).reshape(dim, nf)
        vol = np.asarray(mesh.cellVolumes, dtype=float)

        dirichlet = np.zeros(nf, bool)
        value = np.zeros(nf)
        traction = np.zeros(nf)
        for side, mask in _side_masks(mesh, names).items():
            bc = problem.boundaries[side]
            if bc.kind == "dirichlet":
                dirichlet |= mask
                value[mask] = bc.value
            elif bc.kind == "stress":  # a prescribed traction eta du/dn = value [Pa]: a known boundary flux
                traction[mask] = bc.value
            elif bc.kind != "neumann":
                raise ValueError(f"boundary {side}: unknown kind {bc.kind!r}")

        f_int = np.flatnonzero(interior)
        f_dir = np.flatnonzero(dirichlet)
        f_neu = np.flatnonzero(~interior & ~dirichlet)
        # weight of cell 0 in the face value: the share of the distance on cell 1's side
        w0 = np.ones(nf)
        w0[f_int] = np.linalg.norm(xc[:, c1[f_int]] - xf[:, f_int], axis=0) / dist[f_int]

        # face values u_f = Fv u + fv_wall (for the Green-Gauss cell gradient)
        rows = np.concatenate([f_int, f_int, f_neu])
        cols = np.concatenate([c0[f_int], c1[f_int], c0[f_neu]])
        vals = np.concatenate([w0[f_int], 1 - w0[f_int], np.ones(len(f_neu))])
        Fv = sp.csr_matrix((vals, (rows, cols)), shape=(nf, nc))
        fv_wall = np.where(dirichlet, value, 0.0)

        # cell gradient: (1/V) sum_f s A n u_f
        D = sp.csr_matrix((np.concatenate([np.ones(nf), -np.ones(len(f_int))]),
                           (np.concatenate([c0, c1[f_int]]), np.concatenate([np.arange(nf), f_int]))),
                          shape=(nc, nf))
        Gc_blocks, gc_wall = [], []
        for k in range(dim):
            S = D @ sp.diags(area * n[k]) / vol[:, None]
            S = sp.csr_matrix(S)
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
        avg_rows = np.concatenate([f_int, f_int, f_neu])
        avg_cols = np.concatenate([c0[f_int], c1[f_int], c0[f_neu]])
        avg_vals = np.concatenate([w0[f_int], 1 - w0[f_int], np.ones(len(f_neu))])
        Avg = sp.csr_matrix((avg_vals, (avg_rows, avg_cols)), shape=(nf, nc))
        cell_grad = [Avg @ Gc_blocks[k] for k in range(dim)]
        cell_wall = [Avg @ gc_wall[k] for k in range(dim)]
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

        coords_f = {name: xf[k] for k, name in enumerate(names)}
        coords_c = {name: xc[k] for k, name in enumerate(names)}
        return cls(problem, mesh, G, g_wall, D, n, area, vol,
                   np.asarray(problem.pressure(coords_f), float) * np.ones(nf),
                   np.asarray(problem.pressure(coords_c), float) * np.ones(nc),
                   problem.body_force * vol + D @ (area * traction),
                   Gc, gc_wall, dirichlet, value, Gn, gn_wall)

    @property
    def dim(self) -> int:
        return self.normals.shape[0]

    @property
    def n_faces(self) -> int:
        return self.normals.shape[1]

    def face_gradient(self, u):
        return (self.G @ u).reshape(self.dim, self.n_faces) + self.g_wall

    def cell_gradient(self, u):
        return (self.Gc @ u).reshape(self.dim, -1) + self.gc_wall

    def cell_shear_rate(self, u):
        return np.linalg.norm(self.cell_gradient(u), axis=0)

    def face_viscosity(self, u, rheology):
        g = self.face_gradient(u)
        return rheology.viscosity(np.linalg.norm(g, axis=0), self.face_pressure)

    def residual(self, u, rheology):
        g = self.face_gradient(u)
        eta = rheology.viscosity(np.linalg.norm(g, axis=0), self.face_pressure)
        flux = self.areas * eta * np.einsum("kf,kf->f", self.normals, g)
        return self.D @ flux + self.force

    def residual_and_jacobian(self, u, rheology):
        g = self.face_gradient(u)
        mag = np.linalg.norm(g, axis=0)
        eta = rheology.viscosity(mag, self.face_pressure)
        deta = rheology.viscosity_derivative(mag, self.face_pressure)
        gn = np.einsum("kf,kf->f", self.normals, g)
        flux = self.areas * eta * gn
        # d flux / d g_k = A [eta n_k + deta (n.g) g_k / |g|]
        coef = self.areas * deta * gn / np.maximum(mag, _TINY)
        M = sp.hstack([sp.diags(self.areas * eta * self.normals[k] + coef * g[k]) for k in range(self.dim)])
        J = self.D @ (M.tocsr() @ self.G)
        return self.D @ flux + self.force, J.tocsc()

    def residual_floor(self, u, rheology) -> float:
        """|R|_2 that round-off alone can produce at ``u``: each face flux carries the error of its
        difference ``(u_1 - u_0)/d``, about ``eps_mach (|u_0| + |u_1|)/d`` times ``A eta``. Where a
        rigid plug moves (huge regularised viscosity, velocity far from zero) this floor lies well
        above a tight tolerance, and no iteration can go below it."""
        eta = self.face_viscosity(u, rheology)
        spread = abs(self.Gn) @ np.abs(u) + np.abs(self.gn_wall)
        return float(np.finfo(float).eps * np.linalg.norm(abs(self.D) @ (self.areas * eta * spread)))
