"""Newton's method with backtracking line search and continuation in the regularisation scale.

For each scale ``eps_k`` of a decreasing schedule (a few large steps, e.g. 1e-1, 1e-3, 1e-5, target,
in units of sqrt(g/d)), solve ``R(u; eps_k) = 0`` from the previous level's answer:

    J(u) du = -R(u),    u <- u + alpha du,

with ``alpha`` halved until the Armijo condition ``|R(u + alpha du)| <= (1 - 1e-4 alpha) |R|_ref``
holds (Dennis & Schnabel, Numerical Methods for Unconstrained Optimization, 1983, sect. 6.3), where
``|R|_ref`` is the largest of the last ``MEMORY`` residuals: the non-monotone rule of Grippo,
Lampariello & Lucidi (SIAM J. Numer. Anal. 23, 707 (1986)). Across the kink of a non-smooth
regularisation (the cap) the residual norm must rise for a step or two on the way down; a monotone
rule crawled there for hundreds of steps (Bingham film, 1600 cells: 200+ against 40).
Intermediate levels stop at a loose tolerance; the last at ``rtol``. Convergence is measured by the
relative residual ``|R|_2 / |R_ref|_2``, ``R_ref`` the residual of ``u = 0`` (the driving forces).
Where ``rtol`` lies below the round-off floor of the residual (a moving rigid plug), an iteration
that stalls (less than halves the residual) beneath that floor ends the level as converged, and the
record says so (:func:`stalled_at_floor`).
Linear systems are factorised by SuperLU with the ``MMD_AT_PLUS_A`` ordering, which suits these
structurally symmetric matrices better than the default COLAMD (physics.md section 9).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

PERMC_SPEC = "MMD_AT_PLUS_A"
MEMORY = 8  # residuals the non-monotone line search compares against
LINEAR_SOLVER = f"scipy.sparse.linalg.splu (SuperLU, permc_spec={PERMC_SPEC})"


@dataclass
class Record:
    """What an iteration cost: nonlinear iterations, linear solves, residual after each iteration."""

    iterations: int = 0
    linear_solves: int = 0
    history: list = field(default_factory=list)
    converged: bool = False
    message: str = ""
    floor: float = 0.0  # relative residual round-off can produce, at the end
    floor_limited: bool = False


def stalled_at_floor(rec, disc, u, law, ref, r, r_before, reduction=0.5) -> bool:
    """True when the residual ``r`` no longer falls (above ``reduction`` times ``r_before``: half for
    Newton, whose steps square the residual; no decrease at all for a linearly converging Picard)
    and lies beneath the round-off floor of :meth:`Discretization.residual_floor`: the solution is
    as exact as the arithmetic allows."""
    rec.floor = disc.residual_floor(u, law) / ref
    if r <= rec.floor and r > reduction * r_before:
        rec.floor_limited = True
        return True
    return False


def reference_norm(disc, rheology) -> float:
    return max(np.linalg.norm(disc.residual(np.zeros(len(disc.volumes)), rheology)), 1e-300)


def solve_lu(J, rhs):
    return spla.splu(J, permc_spec=PERMC_SPEC).solve(rhs)


def newton(disc, levels, u, rtol, level_rtol, max_iterations, line_search=True,
           linearization=None, progress=None) -> tuple[np.ndarray, Record]:
    """Solve on each rheology of ``levels`` in turn (the last is the target). ``linearization``
    (default: the exact primal Jacobian of ``disc``) supplies ``residual_and_jacobian(u, law)`` and
    is told of every accepted step through ``accept(du, alpha)``, e.g. :class:`PrimalDual`.
    ``progress(level, levels, residual, tolerance, record)`` is called after every iteration."""
    rec = Record()
    ref = reference_norm(disc, levels[0])
    linearize = linearization.residual_and_jacobian if linearization else disc.residual_and_jacobian
    for k, law in enumerate(levels):
        tol = rtol if k == len(levels) - 1 else max(rtol, level_rtol)
        R, J = linearize(u, law)
        r = np.linalg.norm(R) / ref
        recent = [r]
        while r > tol:
            if rec.iterations >= max_iterations:
                rec.message = f"no convergence in {max_iterations} Newton iterations (residual {r:.2e})"
                return u, rec
            du = solve_lu(J, -R)
            rec.linear_solves += 1
            alpha = 1.0
            r_merit = max(recent[-MEMORY:])  # non-monotone reference (Grippo et al. 1986)
            while True:
                trial = u + alpha * du
                r_trial = np.linalg.norm(disc.residual(trial, law)) / ref
                if not line_search or r_trial <= (1 - 1e-4 * alpha) * r_merit or alpha < 1e-6:
                    break
                alpha *= 0.5
            u = trial
            if linearization:
                linearization.accept(du, alpha)
            R, J = linearize(u, law)
            r, r_before = np.linalg.norm(R) / ref, r
            recent.append(r)
            rec.iterations += 1
            rec.history.append(r)
            if progress:
                progress(k, len(levels), r, tol, rec)
            if r > tol and stalled_at_floor(rec, disc, u, law, ref, r, r_before):
                break
    rec.converged = True
    rec.floor = disc.residual_floor(u, levels[-1]) / ref
    return u, rec


# -- the primal-dual linearisation of a yield-stress law ---------------------------------------------

class FluxJacobian:
    """``J = sum_k D diag(c_k) G_k`` for face coefficients ``c`` (dim, n_faces), ``c_k`` the
    derivative of the face flux by the k-th component of the face gradient.

    The sparsity pattern is fixed by the mesh, so it is built once; each assembly is then two sparse
    mat-vecs into the CSC data array instead of a chain of sparse products."""

    def __init__(self, disc):
        nf, nc = disc.n_faces, len(disc.volumes)
        Dc = disc.D.tocoo()
        triples = []
        for k in range(disc.dim):
            Gk = disc.G[k * nf:(k + 1) * nf].tocsr()
            counts = np.diff(Gk.indptr)[Dc.col]
            which = np.repeat(np.arange(Dc.nnz), counts)
            first = np.cumsum(counts) - counts
            at = Gk.indptr[Dc.col][which] + np.arange(len(which)) - first[which]
            # int64: the (row, column) keys j * nc + i overflow int32 beyond about 46,000 cells
            triples.append((Dc.row[which].astype(np.int64), Gk.indices[at].astype(np.int64), Dc.col[which],
                            Dc.data[which] * Gk.data[at]))
        keys = np.concatenate([j * nc + i for i, j, _, _ in triples])  # column-major: CSC order
        pattern = np.unique(keys)
        self.indices = (pattern % nc).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(pattern // nc, minlength=nc))]).astype(np.int32)
        self.shape = (nc, nc)
        self.maps = [sp.csr_matrix((v, (np.searchsorted(pattern, j * nc + i), f)), shape=(len(pattern), nf))
                     for i, j, f, v in triples]

    def assemble(self, c) -> sp.csc_matrix:
        data = sum(m @ ck for m, ck in zip(self.maps, c))
        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)


class PrimalDual:
    """Newton linearisation with the yield stress as a dual face variable.

    For a law ``eta = tau_y(P) r(|g|) + eta_rate(|g|, P)`` (a :class:`YieldStressLaw`), the yield part
    of the face flux ``w = tau_y r(|g|) g`` is carried as its own unknown and linearised in the
    multiplied form ``w / r(|g|) - tau_y g = 0`` (Chan, Golub & Mulet, SIAM J. Sci. Comput. 20, 1964
    (1999), for the same singularity in total-variation problems). Eliminating ``dw`` face by face
    leaves the primal residual and a Jacobian of the same 9-point pattern whose yield block is

        tau_y r I + (r'/r) w g^T/|g|    instead of    tau_y (r I + r' g g^T/|g|),

    identical once ``w`` is consistent, i.e. at the solution. Where ``|g| >> eps`` but the material
    has not yielded (a static zone just after a drop in ``eps``), the primal block has almost no
    stiffness along ``g`` and Newton crawls; the dual one keeps ``(tau_y - |w|)/|g|``. After each step
    ``w`` moves by the same fraction ``alpha`` and is projected back onto ``|w| <= tau_y``; when the
    line search had to cut the step below ``RESTART_BELOW``, ``w`` restarts from its consistent value.
    """

    name = "primal-dual (yield stress as a dual face variable, Chan-Golub-Mulet)"
    RESTART_BELOW = 1.0 / 64

    def __init__(self, disc):
        self.disc = disc
        self.flux_jacobian = FluxJacobian(disc)
        self.w = None

    @staticmethod
    def applies(problem) -> bool:
        from ..rheology.base import YieldStressLaw

        law = problem.rheology
        return isinstance(law, YieldStressLaw) and law.regularization.kind != "none"

    def residual_and_jacobian(self, u, law):
        d = self.disc
        g = d.face_gradient(u)
        mag = np.linalg.norm(g, axis=0)
        tau_y = law.yield_stress(d.face_pressure)
        r = law.regularization.factor(mag)
        dr = law.regularization.factor_derivative(mag)
        eta_rate = law.rate_viscosity(mag, d.face_pressure)
        deta_rate = law.rate_viscosity_derivative(mag, d.face_pressure)
        if self.w is None:
            self.w = tau_y * r * g
        unit = g / np.maximum(mag, 1e-300)
        gn = np.einsum("kf,kf->f", d.normals, g)
        wn = np.einsum("kf,kf->f", d.normals, self.w)
        c = d.areas * ((tau_y * r + eta_rate) * d.normals + (deta_rate * gn + dr / r * wn) * unit)
        self._state = (g, unit, tau_y, r, dr)
        R = d.D @ (d.areas * (tau_y * r + eta_rate) * gn) + d.force
        return R, self.flux_jacobian.assemble(c)

    def accept(self, du, alpha):
        if alpha < self.RESTART_BELOW:
            # the line search found no descent along the primal-dual direction: start the dual
            # variable again from its consistent value, i.e. take the next step with the primal Jacobian
            self.w = None
            return
        g, unit, tau_y, r, dr = self._state
        dg = (self.disc.G @ du).reshape(g.shape)
        target = tau_y * r * (g + dg) + dr / r * self.w * np.einsum("kf,kf->f", unit, dg)
        w = self.w + alpha * (target - self.w)
        self.w = w * np.minimum(1.0, tau_y / np.maximum(np.linalg.norm(w, axis=0), 1e-300))
