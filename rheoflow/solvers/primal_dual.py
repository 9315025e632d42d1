"""The primal-dual linearisation of a yield-stress law: Newton's Jacobian with the yield stress as a dual
face variable (docs/numerics.md, "Newton").

Its own module because both :class:`~rheoflow.solvers.newton.Newton` (which takes it as its
``linearization``) and :mod:`rheoflow.solvers.elimination` (whose local steps carry it on a patch)
build on it; neither of them is imported here.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..rheology.base import YieldStressLaw
from .sequencing import interpolate_faces


class DualVariable:
    """What the primal-dual linearisations share: the dual variable ``w = tau_y r(|g|) g`` of the yield
    part of the stress (on the FV faces, :class:`PrimalDual`, or the P1 triangles,
    :class:`TrianglePrimalDual`), its consistent start, its move after each accepted step and its
    restart, and its carry from a coarser grid of a sequence. A subclass gives the strain-rate vector of
    an iterate (``_strain_rate``) and of a step (``_strain_step``), the pressure where ``w`` lives
    (``_pressure``) and a coarse grid's ``w`` resampled onto its own (``_resampled``); its ``residual_and_jacobian``
    sets ``_state = (g, e, tau_y, r, r')`` at the step's start."""

    RESTART_BELOW = 1.0 / 64
    w = None

    def _consistent(self, g, law):
        return law.yield_stress(self._pressure) * law.regularization.factor(np.linalg.norm(g, axis=0)) * g

    def warm(self, u, law) -> None:
        """Start the dual variable from its consistent value for ``law`` at ``u`` (the law ``u``
        solves, e.g. at a larger eps), not for the law about to be solved: ``tau_y r(|g|) g`` of the
        strain-rate vector ``g`` of ``u``, as ``residual_and_jacobian`` starts it."""
        self.w = self._consistent(self._strain_rate(u), law)

    def carry(self, coarse: "DualVariable", source, target, law) -> bool:
        """Start from the dual variable of ``coarse`` (converged for ``law`` on ``source``'s coarser grid),
        resampled onto ``target``'s faces or triangles (``_resampled``) and projected onto
        ``|w| <= tau_y``. The stress is as smooth as the velocity where the strain rate is not: started
        from the consistent value of the interpolated velocity instead, the first Newton steps on each
        finer grid were cut by the line search to 1/16-1/2 (FV heap 576 x 640: four damped steps per
        grid, none with the carried stress; 128 x 128: three to five, two of 1/2 with it).
        Returns whether a dual variable was carried."""
        if coarse.w is None:
            return False
        self.w = _onto_yield_disc(self._resampled(coarse, source, target), law.yield_stress(self._pressure))
        return True

    def accept(self, du, alpha):
        """``w`` moves by ``alpha`` toward its linearised update and is projected onto ``|w| <= tau_y``
        (:func:`_moved`); after a step the line search cut below ``RESTART_BELOW`` it restarts from its
        consistent value."""
        if alpha < self.RESTART_BELOW:
            # the line search found no descent along the primal-dual direction: start the dual
            # variable again from its consistent value, i.e. take the next step with the primal Jacobian
            self.w = None
            return
        self.w = _moved(self.w, self._state, self._strain_step(du), alpha)


class PrimalDual(DualVariable):
    """Newton linearisation with the yield stress as a dual face variable.

    For a law ``eta = tau_y(P) r(|g|) + eta_rate(|g|, P)`` (a :class:`YieldStressLaw`), the yield part
    of the face flux ``w = tau_y r(|g|) g`` is carried as its own unknown and linearised in the
    multiplied form ``w / r(|g|) - tau_y g = 0`` (Chan, Golub & Mulet, SIAM J. Sci. Comput. 20, 1964
    (1999), for the same singularity in total-variation problems). Eliminating ``dw`` face by face
    leaves the primal residual and a Jacobian of the same 9-point pattern whose yield block is

        tau_y r I + (r'/r) w g^T/|g|    instead of    tau_y (r I + r' g g^T/|g|),

    identical once ``w`` is consistent, i.e. at the solution. In cylindrical coordinates ``g`` is the
    strain-rate vector ``r grad omega`` (the stretch of :class:`~rheoflow.solvers.operators.Metric`).
    Where ``|g| >> eps`` but the material has not yielded (a static zone just after a drop in ``eps``), the primal block has almost no
    stiffness along ``g`` and Newton crawls; the dual one keeps ``(tau_y - |w|)/|g|``. After each step
    ``w`` moves by the same fraction ``alpha`` and is projected back onto ``|w| <= tau_y``; when the
    line search had to cut the step below ``RESTART_BELOW``, ``w`` restarts from its consistent value.
    """

    name = "primal-dual (yield stress as a dual face variable, Chan-Golub-Mulet)"

    def __init__(self, disc):
        self.disc = disc
        self.w = None

    @property
    def _pressure(self):
        return self.disc.face_pressure

    def _strain_rate(self, u):
        """``gp = s grad u`` on the faces (``s = r`` in cylindrical coordinates, else 1)."""
        return self.disc.metric.stretch_face * self.disc.face_gradient(u)

    def _strain_step(self, du):
        return self.disc.metric.stretch_face * (self.disc.G @ du).reshape(self._state[0].shape)

    @staticmethod
    def applies(problem) -> bool:
        law = problem.rheology
        return (isinstance(law, YieldStressLaw) and law.regularization.kind != "none"
                and not problem.equations)

    def _resampled(self, coarse, source, target):
        """The coarse faces' dual variable on these faces (:func:`~rheoflow.solvers.sequencing.interpolate_faces`)."""
        return interpolate_faces(coarse.w, source, target)

    def residual_and_jacobian(self, u, law):
        d = self.disc
        s = d.metric.stretch_face  # the strain rate is gp = s g (s = r in cylindrical coordinates, else 1)
        g = d.face_gradient(u)
        gp = s * g
        mag = np.linalg.norm(gp, axis=0)
        tau_y = law.yield_stress(d.face_pressure)
        r = law.regularization.factor(mag)
        dr = law.regularization.factor_derivative(mag)
        eta_rate = law.rate_viscosity(mag, d.face_pressure)
        deta_rate = law.rate_viscosity_derivative(mag, d.face_pressure)
        if self.w is None:
            self.w = tau_y * r * gp
        unit = gp / np.maximum(mag, 1e-300)
        gn = np.einsum("kf,kf->f", d.normals, g)
        wn = np.einsum("kf,kf->f", d.normals, self.w)
        # d flux / d g_k, the flux A w (tau_y r + eta_rate) n.g with w the dual part in gp units
        c = d.areas * ((tau_y * r + eta_rate) * d.normals + (deta_rate * s * gn + dr / r * wn) * unit)
        self._state = (gp, unit, tau_y, r, dr)
        R = d.D @ (d.areas * (tau_y * r + eta_rate) * gn) + d.force
        J = d.flux_jacobian.assemble(c)
        if d.has_robin:
            return R - d.robin * u, (J - sp.diags(d.robin)).tocsc()
        return R, J


def _moved(w, state, dg, alpha):
    """The dual variable ``w`` moved by ``alpha`` toward its linearised update for the strain-rate step
    ``dg`` (``w / r(|g|) - tau_y g = 0`` linearised: ``tau_y r (g + dg) + (r'/r) w (e.dg)``), projected
    onto ``|w| <= tau_y``; ``state = (g, e, tau_y, r, r')`` at the step's start."""
    g, unit, tau_y, r, dr = state
    target = tau_y * r * (g + dg) + dr / r * w * np.einsum("kf,kf->f", unit, dg)
    return _onto_yield_disc(w + alpha * (target - w), tau_y)


def _onto_yield_disc(w, tau_y):
    """The face vectors ``w`` projected onto ``|w| <= tau_y`` (the admissible stresses)."""
    return w * np.minimum(1.0, tau_y / np.maximum(np.linalg.norm(w, axis=0), 1e-300))


class TrianglePrimalDual(DualVariable):
    """The primal-dual linearisation of :class:`PrimalDual` on the P1 dual mesh
    (``solver.discretization: p1_dual``, :mod:`rheoflow.solvers.dual_system`): the yield part of each
    triangle's stress, ``w_T = tau_y r(|g_T|) g_T``, is the dual variable, linearised in the multiplied
    form ``w / r(|g|) - tau_y g = 0`` as on the FV faces. Per triangle the stress derivative is

        (tau_y r + eta_rate) I + eta_rate' |g| e e^T + (r'/r) sym(w e^T),    e = g/|g|,

    the primal one where ``w`` is consistent. Symmetrised (``sym(A) = (A + A^T)/2``; Chan, Golub & Mulet
    1999 symmetrise likewise) so that the Jacobian stays negative definite like the P1 energy's Hessian:
    the yield block's eigenvalues are at least ``tau_y r + (r'/r) |w|``, positive for ``|w| <= tau_y``
    (Bercovier-Engelman: ``tau_y (sqrt(s^2 + eps^2) - s)/(s^2 + eps^2)`` at ``|w| = tau_y``), so every
    direction descends the energy the line search tests. Measured on the heap 72 x 80: 21 Newton
    iterations against the primal Jacobian's 51, the same answer to 5e-15."""

    name = "primal-dual (yield stress as a dual triangle variable, Chan-Golub-Mulet, symmetrised)"

    def __init__(self, op):
        self.op = op  # the dual mesh (rheoflow.solvers.dual_mesh.DualMesh)
        self.w = None

    @property
    def _pressure(self):
        return self.op.pressure

    def _strain_rate(self, u):
        return self.op.gradient(u)

    def _strain_step(self, du):
        return (self.op.G @ du).reshape(self._state[0].shape)

    def _resampled(self, coarse, source, target):
        """The coarse mesh's dual variable on these triangles (:meth:`~rheoflow.solvers.dual_mesh.DualMesh.
        resample_elements`)."""
        return self.op.resample_elements(coarse.w, coarse.op)

    def residual_and_jacobian(self, u, law):
        op = self.op
        P = op.pressure
        g = self._strain_rate(u)
        mag = np.linalg.norm(g, axis=0)
        tau_y, r, dr = law.yield_stress(P), law.regularization.factor(mag), law.regularization.factor_derivative(mag)
        eta_rate = law.rate_viscosity(mag, P)
        if self.w is None:
            self.w = tau_y * r * g
        e = g / np.maximum(mag, 1e-300)
        self._state = (g, e, tau_y, r, dr)
        iso = tau_y * r + eta_rate
        along, dual = law.rate_viscosity_derivative(mag, P) * mag, dr / r
        w = self.w
        J = op.assemble(iso + along * e[0] ** 2 + dual * w[0] * e[0], iso + along * e[1] ** 2 + dual * w[1] * e[1],
                        along * e[0] * e[1] + 0.5 * dual * (w[0] * e[1] + w[1] * e[0]))
        return op.balance(u, iso * g), J
