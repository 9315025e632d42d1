"""P1 elements on the dual triangulation of a 2-D finite-volume grid: the discretisation of the exact
yield-stress solve in 2-D (docs/numerics.md, "Exact yield stress"; docs/physics.md section 4b), Cartesian
or cylindrical ``(r, z)``.

The exact solve needs a discrete problem that is a convex minimisation, so that its minimiser has compact
rigid zones; the finite-volume face gradient is not the gradient of a discrete energy (its tangential part
averages two cells' Green-Gauss gradients) and its limit has none. Here the discrete problem is

    minimise  E(u) = sum_T w_T [Phi(|g_T|, P_T) + tau_y(P_T) |g_T|] - sum_i f V_i u_i,

``Phi(s, P) = int_0^s eta_rate(t, P) t dt`` the potential of the bounded viscous part, ``g_T`` the
gradient of the piecewise-linear interpolant of the nodal values on triangle ``T``. The nodes are the FV
cell centres (the unknowns: the cell-centred velocity the scene reads, in FiPy order) and the side face
centres (and corners): on a wall they carry the wall velocity; on a free side where the pressure does not
vanish (a symmetry plane) a side node is the mirror image of its cell's node, the same unknown, so that the
half cell beside the side carries its tangential gradient and no normal one; a free surface (``P = 0`` on
it) has no side nodes: the half cell under it carries no energy. Measured on the heap (Q* at 18 x 20,
36 x 40, 72 x 80): without surface nodes 19.805, 19.161, 19.062 (second order); with mirror nodes there
16.239, 18.145, 18.790 (order 1.5, and 1.6x the Newton iterations; with a residual-norm line search the
iteration diverged). The force is lumped on the nodes by cell volume (``f V_i``, the FV cell's load, the half
cell under a free surface included); the Galerkin load ``f int phi_i`` with the surface strip's load added
on the top row converged at first order only (Q* 16.05, 17.74, 18.53, 18.85 at 18 x 20 ... 144 x 160).
In 1-D this is exactly the FV two-point scheme.

Each rectangle of four neighbouring nodes is split both ways (lower-left/upper-right and
lower-right/upper-left) and the two P1 energies are averaged: four "corner triangles" per rectangle,
weight ``|rectangle|/4`` each, the gradient of the one at a corner taken from the two rectangle edges that
meet there. No diagonal is preferred, and the stiffness has the 9-point stencil of the FV Jacobian. The pressure of all four is the rectangle
centre's (midpoint rule).

The stationarity condition is ``R(u) = -G^T (w lam) + f V = 0`` with ``lam_T`` the stress vector of
triangle ``T`` (the law's: ``(tau_y + eta_rate |g|) g/|g|``, or ``|lam| <= tau_y`` where ``g = 0``):
the same ``R = divergence(lam) + force`` form as the FV balance, so :class:`rheoflow.solvers.exact.
ProximalSystem` drives either discretisation.

In cylindrical coordinates (the split-bottom cell, physics.md 4b) the unknown is ``omega = u/r`` at the
same nodes, the strain rate ``g_T = r_T grad omega_T`` (``(r d(u/r)/dr, du/dz)``, ``r_T`` the radius of
the triangle's centroid) and the weight ``w_T r_T``; wall nodes carry ``u_wall/r`` (on the axis its limit),
the load is ``f r^2 V_i``, and the axis (no flux) gets mirror nodes like a symmetry plane.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..problem import Cylindrical

_TINY = 1e-300


def _unloaded(problem, k, at, axes) -> bool:
    """True if the pressure vanishes on the side ``axes[k] = at`` (a free surface)."""
    other = axes[1 - k].centres
    side = {axes[k].name: np.full_like(other, at), axes[1 - k].name: other}
    return bool(np.all(np.asarray(problem.pressure(side), float) <= 0.0))


def unsupported(problem) -> str | None:
    """Why this discretisation cannot take ``problem`` (None if it can): 2-D (Cartesian or (r, z)), each side a wall
    or a free side."""
    if problem.dimension != 2:
        return "it is for 2-D problems"
    names = [a.name for a in problem.axes]
    for k, axis in enumerate(names):
        for end in ("min", "max"):
            bc = problem.velocity.boundaries[f"{axis}_{end}"]
            if bc.kind not in ("dirichlet", "neumann"):
                return f"boundary {axis}_{end} is {bc.kind} (walls and free sides only)"
    return None


def _node_grid(problem):
    """``(coords, node)``: the node coordinates of each direction (cell centres, and the side nodes of
    walls and symmetry planes; none on a free surface) and, on the node grid, each node's unknown
    (the cell index in FiPy order, y fastest; -1 on a wall node)."""
    spec = problem.velocity
    ay, az = problem.axes
    coords, ids = [], []
    for k, axis in enumerate((ay, az)):
        x, index = [axis.faces[0], *axis.centres, axis.faces[-1]], [-1, *range(axis.cells), -1]
        for at, end, cell in ((0, "min", 0), (-1, "max", axis.cells - 1)):
            bc = spec.boundaries[f"{axis.name}_{end}"]
            if bc.kind == "dirichlet":
                continue  # a wall node: known (-1)
            if _unloaded(problem, k, axis.faces[at], (ay, az)):
                x.pop(at)  # a free surface: no node (the half cell beside it carries no energy)
                index.pop(at)
            else:
                index[at] = cell  # a symmetry plane: the mirror image of the last cell's node
        coords.append(np.array(x))
        ids.append(np.array(index))
    iy, iz = np.meshgrid(*ids, indexing="ij")
    return coords, np.where((iy >= 0) & (iz >= 0), iy + iz * ay.cells, -1)


def _wall_values(problem, coords, cylindrical):
    """The unknown's value at each wall node of the node grid (0 elsewhere): each wall side's value,
    averaged where two walls meet; in cylindrical coordinates of the unknown omega = u/r, on the axis
    its limit u(r)/r at r = 1e-9 R."""
    spec = problem.velocity
    ay, az = problem.axes
    Y, Z = np.meshgrid(*coords, indexing="ij")
    radius = np.maximum(Y, 1e-9 * ay.faces[-1]) if cylindrical else np.ones(Y.shape)
    value, count = np.zeros(Y.shape), np.zeros(Y.shape)
    point = {ay.name: radius if cylindrical else Y, az.name: Z}
    for k, axis in enumerate((ay, az)):
        for end, at in (("min", 0), ("max", -1)):
            bc = spec.boundaries[f"{axis.name}_{end}"]
            if bc.kind != "dirichlet":
                continue
            on = np.zeros(Y.shape, bool)
            if k == 0:
                on[at, :] = True
            else:
                on[:, at] = True
            v = bc.evaluate(bc.value, {n: c[on] for n, c in point.items()}, int(on.sum()))
            value[on] += v / radius[on]
            count[on] += 1
    return np.where(count > 0, value / np.maximum(count, 1), 0.0)


def _triangles(problem, coords, cylindrical):
    """``(nodes, b, weights, pressure)`` of the corner triangles: per rectangle of the node grid and per
    corner, the corner node, its y- and its z-neighbour (flat indices into the node grid), the gradient
    weights ``g_T = sum_a b[T, a] u_a``, the weight ``|T|`` (``|T| r_T`` in (r, z)) and the pressure at
    the rectangle's centre."""
    ay, az = problem.axes
    shape = (len(coords[0]), len(coords[1]))
    A, B = np.meshgrid(np.arange(shape[0] - 1), np.arange(shape[1] - 1), indexing="ij")
    A, B = A.ravel(), B.ravel()
    hy = coords[0][A + 1] - coords[0][A]
    hz = coords[1][B + 1] - coords[1][B]
    centre = {ay.name: 0.5 * (coords[0][A] + coords[0][A + 1]),
              az.name: 0.5 * (coords[1][B] + coords[1][B + 1])}
    P = np.asarray(problem.pressure(centre), float) * np.ones(len(A))
    tri_nodes, tri_b, tri_w = [], [], []
    for da, db in ((0, 0), (1, 0), (0, 1), (1, 1)):
        sy, sz = 1 - 2 * da, 1 - 2 * db  # +1 if the neighbour lies at larger y (z)
        ca, cb = A + da, B + db
        corners = (ca, cb), (ca + sy, cb), (ca, cb + sz)
        tri_nodes.append(np.stack([np.ravel_multi_index(c, shape) for c in corners], axis=1))
        b = np.zeros((len(A), 3, 2))
        b[:, 0, 0], b[:, 1, 0] = -sy / hy, sy / hy
        b[:, 0, 1], b[:, 2, 1] = -sz / hz, sz / hz
        w = hy * hz / 4
        if cylindrical:  # d_T = r_T grad omega_T, weight |T| r_T (r dr dz), r_T the centroid's radius
            r_T = (2 * coords[0][ca] + coords[0][ca + sy]) / 3
            b *= r_T[:, None, None]
            w = w * r_T
        tri_b.append(b)
        tri_w.append(w)
    return (np.concatenate(tri_nodes), np.concatenate(tri_b), np.concatenate(tri_w),
            np.concatenate([P] * 4))


class DualMesh:
    """The P1 operators (see the module docstring) of ``problem``'s velocity; the interface
    :class:`rheoflow.solvers.exact.ProximalSystem` uses: ``pressure``, ``weights`` (per triangle),
    ``gradient``, ``divergence``, ``balance``, ``jacobian``, ``floor``, ``g_wall``, ``n_cells``,
    ``incidence`` (cell x triangle, 1 where the cell's node is a vertex)."""

    variational = True  # the balance is the gradient of the energy: a line search on it is sound

    def __init__(self, problem):
        why = unsupported(problem)
        if why:
            raise ValueError(f"dual-mesh P1: {why}")
        ay, az = problem.axes
        self.n_cells = ay.cells * az.cells
        self.dim = 2
        cylindrical = isinstance(problem.coordinates, Cylindrical)
        coords, node = _node_grid(problem)
        value = _wall_values(problem, coords, cylindrical)
        flat, self.b, self.weights, self.pressure = _triangles(problem, coords, cylindrical)
        # for the cell shear rate beside a free surface: where each triangle's gradient components sit
        # (the corner's coordinates, the midpoint of the corner's edge along each axis)
        Y, Z = np.meshgrid(*coords, indexing="ij")
        # the four families of corner triangles (one per corner of the node grid's rectangles, _triangles'
        # order), each on the tensor grid of the rectangles' centres, z fastest: where resample_elements
        # interpolates them
        self._rectangles = [0.5 * (c[1:] + c[:-1]) for c in coords]
        self._families = [self._rectangles[::-1]] * 4
        corner = np.stack([Y.ravel()[flat[:, 0]], Z.ravel()[flat[:, 0]]])
        self._edge_mid = 0.5 * (corner + np.stack([Y.ravel()[flat[:, 1]], Z.ravel()[flat[:, 2]]]))
        self._corner = corner
        self._problem = problem
        m = len(self.weights)
        self.n_elements = m
        self.nodes = node.ravel()[flat]  # unknown index, -1 on a wall node
        wall_u = value.ravel()[flat]
        # a vertex per unknown and per wall node (for the rigid zones' connectivity)
        self._vertex = np.where(self.nodes >= 0, self.nodes, self.n_cells + flat)
        self._vertex_value = np.concatenate([np.full(self.n_cells, np.nan), value.ravel()])
        self.g_wall = np.einsum("eak,ea->ke", self.b, np.where(self.nodes < 0, wall_u, 0.0))
        known = self.nodes >= 0
        rows = np.concatenate([np.nonzero(known)[0] + k * m for k in range(2)])
        cols = np.concatenate([self.nodes[known]] * 2)
        vals = np.concatenate([self.b[..., k][known] for k in range(2)])
        self.G = sp.csr_matrix((vals, (rows, cols)), shape=(2 * m, self.n_cells))
        self.Gt = self.G.T.tocsr()
        load = np.outer(ay.widths * (ay.centres**2 if cylindrical else 1.0), az.widths)  # f u r dr dz = f r^2 omega
        self.force = np.broadcast_to(np.asarray(problem.body_force, float) * load.ravel(order="F"),
                                     (self.n_cells,)).copy()
        e = np.nonzero(known)[0]
        self.incidence = sp.csr_matrix((np.ones(len(e)), (self.nodes[known], e)), shape=(self.n_cells, m))
        self._stiffness_pattern(known)

    def _stiffness_pattern(self, known):
        """Per triangle the 3 x 3 block of its known nodes, summed into CSC: the fixed maps from the
        triangles' coefficients to the Jacobian's data (:meth:`jacobian`)."""
        m = self.n_elements
        pair = known[:, :, None] & known[:, None, :]
        r = np.broadcast_to(self.nodes[:, :, None], (m, 3, 3))[pair]
        c = np.broadcast_to(self.nodes[:, None, :], (m, 3, 3))[pair]
        keys, self._slot = np.unique(c.astype(np.int64) * self.n_cells + r, return_inverse=True)
        # J = sum_T c_T sum_kl C_kl,T b_ak b_bl: per (k, l) a fixed map from triangles to the CSC data
        e, a, b_ = np.nonzero(pair)
        self._maps = []
        for k, l in ((0, 0), (1, 1), (0, 1)):
            v = self.b[e, a, k] * self.b[e, b_, l] + (self.b[e, a, l] * self.b[e, b_, k] if k != l else 0)
            self._maps.append(sp.csr_matrix((v, (self._slot, e)), shape=(len(keys), m)))
        self._indices = (keys % self.n_cells).astype(np.int32)
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(keys // self.n_cells,
                                                                  minlength=self.n_cells))]).astype(np.int32)

    # -- the interface of ProximalSystem ------------------------------------------------------------

    def gradient(self, u):
        return (self.G @ u).reshape(2, self.n_elements) + self.g_wall

    def divergence(self, lam):
        """``-G^T (w lam)``: the nodal balance of the triangle stresses (no force)."""
        return -(self.Gt @ (self.weights * lam).ravel())

    def balance(self, u, lam):
        return self.divergence(lam) + self.force

    def jacobian(self, r, iso, aniso, unit):
        """``d balance / d u`` for ``d lam/d g = r (iso I + aniso unit unit^T)`` per triangle."""
        along = r * aniso
        return self.assemble(r * iso + along * unit[0] ** 2, r * iso + along * unit[1] ** 2,
                             along * unit[0] * unit[1])

    def assemble(self, m00, m11, m01):
        """``d balance / d u = -sum_T w_T b_T^T M_T b_T`` for the symmetric ``d lam/d g = M_T`` per
        triangle, given by its entries ``(M_00, M_11, M_01)``."""
        w = -self.weights
        data = self._maps[0] @ (w * m00) + self._maps[1] @ (w * m11) + self._maps[2] @ (w * m01)
        return sp.csc_matrix((data, self._indices, self._indptr), shape=(self.n_cells, self.n_cells))

    def resample_elements(self, values, source: "DualMesh"):
        """A per-triangle field ``values`` (``(k, n_elements)``) of ``source`` (the dual mesh of another grid
        of the same domain) on this mesh's triangles: within each family of corner triangles,
        piecewise-linear in the rectangle centres (constant beyond the outer ones), as the FV faces'
        :func:`~rheoflow.solvers.sequencing.interpolate_faces` does per family of faces."""
        from .sequencing import resample_families

        return resample_families(np.asarray(values, float), source._families, self._families)

    def floor(self, u, r) -> float:
        """|R|_2 that round-off alone can produce: each gradient carries ``eps_mach`` times its
        differences' terms."""
        spread = (abs(self.G) @ np.abs(u)).reshape(2, -1) + np.abs(self.g_wall)
        return float(np.finfo(float).eps * np.linalg.norm(abs(self.Gt) @ (self.weights * r * spread).ravel()))

    def rigid_velocity(self, u, strain):
        """``u`` with each rigid zone at its one velocity (:func:`rigid_zones_at_rest`): the nodes joined
        by triangles of zero strain rate (``strain``)."""
        rigid = np.linalg.norm(strain, axis=0) == 0
        return rigid_zones_at_rest(u, self._vertex[rigid], self._vertex_value)

    def cell_shear_rate(self, u, strain, law):
        """Per cell, the weighted mean strain rate ``|d|`` of the triangles at its node; at a node beside a
        free surface (no nodes beyond it), the rate whose stress has the normal part of :meth:`_surface_parts`
        (docs/numerics.md, "The cell shear rate at a free surface or traction face"): all of that node's
        triangles lie on one side of it, their mean rate is that of a point half a cell deeper, where
        ``|gd| ~ sqrt(depth)`` is larger by a grid-independent factor (1.29 on the heap's top row).
        ``law`` is the law of the answer (not necessarily the one the mesh was built with: a re-solve at
        another eps reuses the mesh)."""
        from .operators import _flow_curve_rate

        w = self.incidence @ self.weights
        rate = (self.incidence @ (self.weights * np.linalg.norm(strain, axis=0))) / np.maximum(w, _TINY)
        for cells, normal_stress, tangential_rate, pressure in self._surface_parts(strain, law):
            at_stress = _flow_curve_rate(law, normal_stress, tangential_rate, pressure)
            rate[cells] = np.where(np.isfinite(at_stress), at_stress, rate[cells])
        return rate

    def _surface_parts(self, strain, law):
        """Per free-surface side (normal to axis k, at ``x_s``): its cells, the normal stress at their
        nodes and the tangential rate there, and their pressure. The normal stress ``lam_k`` of each
        triangle at the node sits at the midpoint of its edge along k, between the node and its
        neighbour away from the surface; it is interpolated linearly to the node from the surface, where
        it vanishes (weights ``w_T``; the stress ``|lam| d/|d|`` of the law, 0 on a rigid triangle, whose
        stress is not unique). The tangential rate is the mean ``d_j`` of the node's triangles whose edge
        along the other axis j lies on the node's own line (at its distance from the surface)."""
        problem = self._problem
        axes = problem.axes
        mag = np.linalg.norm(strain, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(mag > 0, law.stress(mag, self.pressure) / mag, 0.0) * strain
        centres = np.meshgrid(axes[0].centres, axes[1].centres, indexing="ij")
        x = [c.ravel(order="F") for c in centres]  # FiPy order: the first axis fastest
        P = np.asarray(problem.pressure({a.name: c for a, c in zip(axes, x)}), float) * np.ones(self.n_cells)
        inc = self.incidence
        for k, axis in enumerate(axes):
            j = 1 - k
            for end, at in (("min", 0), ("max", -1)):
                bc = problem.velocity.boundaries[f"{axis.name}_{end}"]
                if bc.kind != "neumann" or not _unloaded(problem, k, axis.faces[at], axes):
                    continue
                x_s = axis.faces[at]
                cells = np.flatnonzero(np.isclose(x[k], axis.centres[at]))
                pairs = inc[cells].tocoo()  # (row among cells, triangle) of every node-triangle pair
                r, t = pairs.row, pairs.col
                n, w, x_node = len(cells), self.weights[t], x[k][cells][r]
                share = (x_s - x_node) / (x_s - self._edge_mid[k][t])  # the node's depth over the edge's
                normal = np.bincount(r, w * share * lam[k][t], n) / np.maximum(np.bincount(r, w, n), _TINY)
                line = w * np.isclose(self._corner[k][t], x_node)
                tangential = np.bincount(r, line * strain[j][t], n) / np.maximum(np.bincount(r, line, n), _TINY)
                yield cells, np.abs(normal), np.abs(tangential), P[cells]


def rigid_zones_at_rest(u, elements, vertex_value):
    """``u`` with each rigid zone at its one velocity. ``elements`` (m, k) lists the vertices of each rigid
    element (a triangle, or a face's two cells): vertices ``< n`` are the unknowns, the others wall points
    of value ``vertex_value[v]`` (``n = len(u)``; NaN for the unknowns). Vertices joined by elements of zero
    strain rate share a value in the exact discrete solution, which the iterative solve meets to its
    tolerance only (heap: 1e-10 of the flow). A zone touching walls of one velocity takes it, a free plug
    the mean of its nodes; a zone between walls of different velocities is left."""
    from scipy.sparse.csgraph import connected_components

    n_cells, n = len(u), len(vertex_value)
    if not len(elements):  # no rigid element: every zone flows
        return np.array(u, float)
    v = np.asarray(elements, int).reshape(len(elements), -1)
    rows = np.repeat(v[:, 0], v.shape[1] - 1)
    cols = v[:, 1:].ravel()
    edges = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    _, label = connected_components(edges, directed=False)
    touched = np.zeros(n, bool)
    touched[v.ravel()] = True
    out = np.array(u, float)
    for zone in np.unique(label[touched]):
        members = np.flatnonzero((label == zone) & touched)
        walls, free = members[members >= n_cells], members[members < n_cells]
        if len(walls):
            values = vertex_value[walls]
            if np.ptp(values) <= 1e-12 * np.max(np.abs(values), initial=0.0):
                out[free] = values[0]
        elif len(free):
            out[free] = np.mean(out[free])
    return out
