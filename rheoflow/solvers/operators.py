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

import math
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


def _traction_faces(spec, mesh, names, face_pressure, cell_pressure) -> np.ndarray:
    """The velocity's boundary faces whose stress is imposed and not zero by symmetry: ``Traction`` and
    ``Robin`` faces, and ``Free`` faces where the pressure vanishes (a free surface; relative to the
    largest cell pressure, 1e-12). A ``Free`` face under pressure is a symmetry plane (as on the dual
    mesh, :mod:`.dual_mesh`), where the field is even and the Green-Gauss gradient is second order."""
    out = np.zeros(len(face_pressure), bool)
    if not spec.velocity:
        return out
    floor = 1e-12 * float(np.max(np.abs(cell_pressure), initial=0.0))
    for side, mask in _side_masks(mesh, names).items():
        kind = spec.boundaries[side].kind
        if kind in ("stress", "robin"):
            out |= mask
        elif kind == "neumann":
            out |= mask & (face_pressure <= floor)
    return out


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
    # per face, the known part of the boundary flux density over the flux weight (tau/s on a stress face,
    # k u_inf on a Robin face) and the Robin coefficient of q_0; the faces of :func:`_traction_faces`
    # (for :meth:`cell_shear_rate`; the residual uses ``force`` and ``robin``)
    known_flux: np.ndarray | None = None
    robin_face: np.ndarray | None = None
    traction: np.ndarray | None = None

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
        face_pressure = np.asarray(problem.pressure(coords_f), float) * np.ones(nf)
        cell_pressure = np.asarray(problem.pressure(coords_c), float) * np.ones(nc)
        traction = _traction_faces(spec, mesh, names, face_pressure, cell_pressure)
        return cls(problem, spec, None, metric, G, g_wall, D, n, area, vol, face_pressure, cell_pressure,
                   force, Gc, gc_wall, dirichlet, value, Gn, gn_wall, Fv, fv_wall, robin_cell,
                   known_flux, robin_face, traction)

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

    def green_gauss_shear_rate(self, q):
        """``s |grad q|`` per cell, the Green-Gauss gradient (a linear, differentiable function of ``q``)."""
        return self.metric.stretch_cell * np.linalg.norm(self.cell_gradient(q), axis=0)

    def cell_shear_rate(self, q, rheology=None):
        """The cell shear rate ``|gd|`` of the solution ``q`` (the result's field; docs/numerics.md, "The
        cell shear rate at a free surface or traction face").

        The Green-Gauss rate (:meth:`green_gauss_shear_rate`), except in the cells of
        :meth:`traction_cells` (a free-surface, imposed-stress or Robin face) where ``rheology`` (default:
        the problem's law) is local. There the Green-Gauss gradient takes the face value of the traction
        face to be the cell's, i.e. a zero normal gradient on it, and its normal component is off by a
        grid-independent factor (0.707 in the incline's top cell: ``|gd| ~ sqrt(depth)`` under a free
        surface; about 0.5 beside an imposed stress). The stress is smooth there (linear in depth on an
        incline) and known on the face, so the normal part is taken from it (:meth:`traction_parts`)
        and the rate is the root ``|gd|`` of the law's flow curve with that normal stress and the
        Green-Gauss tangential gradient (:func:`_flow_curve_rate`). A law with fields of its own keeps
        the Green-Gauss rate (its flux needs the fields; its equation reports its own rate,
        :meth:`FieldEquation.cell_shear_rate`), and so does a cell where the law carries no finite rate
        at the reconstructed stress."""
        rate = self.green_gauss_shear_rate(q)
        law = self.problem.rheology if rheology is None else rheology
        cells = self.traction_cells
        if not len(cells) or not law.local:
            return rate
        normal_stress, tangential_rate = self.traction_parts(q, law, cells)
        at_stress = _flow_curve_rate(law, normal_stress, tangential_rate, self.cell_pressure[cells])
        rate[cells] = np.where(np.isfinite(at_stress), at_stress, rate[cells])
        return rate

    @property
    def traction_cells(self) -> np.ndarray:
        """The cells with a face of :func:`_traction_faces` (imposed stress, Robin, free surface)."""
        if "_traction_cells" not in self.__dict__:
            faces = self.traction if self.traction is not None else np.zeros(self.n_faces, bool)
            self.__dict__["_traction_cells"] = np.flatnonzero(abs(self.D) @ faces.astype(float))
        return self.__dict__["_traction_cells"]

    def traction_parts(self, q, law, cells):
        """Per cell of ``cells``: ``|tau_n|`` [Pa], the stress along the axes normal to its traction
        faces, and ``|gd_t|`` [1/s], the Green-Gauss shear rate along the other axes.

        The stress component along axis k is the mean of the flux densities of the cell's two faces
        normal to k (the lowest-order Raviart-Thomas reconstruction, exact for a flux linear along the
        axis), divided by the flux weight at the centre: the known ``w (tau - k q_0)`` of the traction
        face (0 on a free surface) and the residual's ``w eta(|gd_f|, P_f) n.g_f`` on the face opposite
        (written ``w |tau_f| n.g_f / |gd_f|``: 0 on a rigid face of an exact law). The interpolated
        quantity is the flux density, not the stress: in cylindrical coordinates ``r^2 tau``, constant
        across an annulus. The tangential components are not taken from stresses: the faces normal to
        them carry, in their own tangential gradient, the normal gradient of the cells beside the
        traction face, defect included (their face viscosity is the residual's, docs/numerics.md)."""
        incidence = abs(self.D).tocsr()[cells]
        faces = np.unique(incidence.indices)
        g = self.face_gradient(q)[:, faces]
        mag = self.metric.stretch_face[faces] * np.linalg.norm(g, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(mag > 0, law.stress(mag, self.face_pressure[faces]), 0.0)
            flux = self.metric.flux[faces] * np.where(
                mag > 0, tau * np.einsum("kf,kf->f", self.normals[:, faces], g) / mag, 0.0)
        at = faces[self.traction[faces]]
        owner = np.asarray(abs(self.D)[:, at].argmax(axis=0)).ravel()  # a boundary face's one cell (the
        # largest entry of its column, not the CSR indices: a degenerate grid, 5e-324 m deep, stores more)
        flux[self.traction[faces]] = self.metric.flux[at] * (self.known_flux[at] - self.robin_face[at] * q[owner])
        density = np.zeros(self.n_faces)
        density[faces] = flux
        gradient = self.metric.stretch_cell[cells] * self.cell_gradient(q)[:, cells]
        weight = self.metric.mass[cells] / self.metric.stretch_cell[cells]  # w/s at the centre
        normal, tangential = np.zeros(len(cells)), np.zeros(len(cells))
        for k in range(self.dim):
            along = np.abs(self.normals[k]) > 0.5
            stressed = incidence @ (self.traction & along).astype(float) > 0
            component = 0.5 * (incidence @ (density * self.normals[k] * along)) / weight
            normal += np.where(stressed, component, 0.0) ** 2
            tangential += np.where(stressed, 0.0, gradient[k]) ** 2
        return np.sqrt(normal), np.sqrt(tangential)

    def cell_shear_rate_jacobian(self, q) -> sp.csr_matrix:
        """d |gd_c| / d q of :meth:`green_gauss_shear_rate`, the cell shear rate a law with fields of its
        own sees (:meth:`cell_shear_rate` of such a law; zero where the gradient vanishes)."""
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


# [ln 1/s] the rates the root find may try: their squares stay finite (a regularisation sqrt(|gd|^2 + eps^2)
# overflows at 1e300 1/s and would make mu(I)'s stress there (mu_2 - mu_s) P instead of mu_2 P)
_LN_RATES = (math.log(1e-150), math.log(1e150))
_BISECTIONS = 64  # halvings of that bracket (about 690 wide in ln|gd|): to about 1e-16 of |gd|


def _flow_curve_rate(law, normal_stress, tangential_rate, pressure) -> np.ndarray:
    """``|gd| >= gd_t`` whose stress has the normal part ``tau_n``: the root of
    ``|tau|(|gd|, P) sqrt(1 - gd_t^2/|gd|^2) = tau_n`` (the stress vector is ``|tau| gd/|gd|``), with
    ``|tau|`` the law's flow curve as configured (its regularisation included, so that the result's
    ``eta |gd|`` is consistent with it). The left side rises monotonically from 0 at ``|gd| = gd_t``; the
    root is bracketed in ``ln|gd|`` between ``gd_t`` (or 1e-150 1/s) and 1e150 1/s and bisected, all
    cells at once. Bisection rather than :func:`rheoflow.rheology.numerics.invert`, whose scipy root find
    would import ``scipy.optimize`` on every run's path (0.2 s of start-up; tests/test_cli_conventions.py).
    ``gd_t`` where ``tau_n = 0`` or where the curve starts at or above it (an exact yield stress not
    exceeded), ``inf`` where no finite rate carries ``tau_n``."""
    rate = np.array(tangential_rate, float)
    solve = np.flatnonzero(normal_stress > 0)
    if not len(solve):
        return rate
    target, P, gt = normal_stress[solve], pressure[solve], rate[solve]

    def short(ln_rate):  # True where the normal stress at exp(ln_rate) is still below the target
        total = np.exp(ln_rate)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            share = np.sqrt(np.maximum(1.0 - (gt / total) ** 2, 0.0))
            return law.stress(total, P) * share < target  # NaN counts as reached

    lo = np.log(np.maximum(gt, math.exp(_LN_RATES[0])))
    hi = np.full(len(solve), _LN_RATES[1])
    reached, unreachable = ~short(lo), short(hi)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        below = short(mid)
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    rate[solve] = np.where(reached, gt, np.where(unreachable, np.inf, np.exp(0.5 * (lo + hi))))
    return rate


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
