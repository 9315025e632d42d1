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


class PrimalDual:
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
    RESTART_BELOW = 1.0 / 64

    def __init__(self, disc):
        self.disc = disc
        self.w = None

    @staticmethod
    def applies(problem) -> bool:
        law = problem.rheology
        return (isinstance(law, YieldStressLaw) and law.regularization.kind != "none"
                and not problem.equations)

    def warm(self, u, law) -> None:
        """Start the dual variable from its consistent value for ``law`` at ``u`` (the law ``u``
        solves, e.g. at a larger eps), not for the law about to be solved: ``tau_y r(|gp|) gp`` of the
        strain-rate vector ``gp = s grad u``, as :meth:`residual_and_jacobian` starts it."""
        d = self.disc
        gp = d.metric.stretch_face * d.face_gradient(u)
        self.w = law.yield_stress(d.face_pressure) * law.regularization.factor(np.linalg.norm(gp, axis=0)) * gp

    def carry(self, coarse: "PrimalDual", source, target, law) -> bool:
        """Start from the dual variable of ``coarse`` (converged for ``law`` on ``source``'s coarser grid),
        interpolated to ``target``'s faces and projected onto ``|w| <= tau_y``. The stress is as smooth
        as the velocity where the strain rate is not: started from the consistent value of the
        interpolated velocity instead, the first Newton steps on each finer grid were cut by the line
        search to 1/16-1/2 (heap 576 x 640: four damped steps per grid, none with the carried stress;
        128 x 128: three to five, two of 1/2 with it).
        Returns whether a dual variable was carried."""
        if coarse.w is None:
            return False
        w = interpolate_faces(coarse.w, source, target)
        tau_y = law.yield_stress(self.disc.face_pressure)
        self.w = _onto_yield_disc(w, tau_y)
        return True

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

    def accept(self, du, alpha):
        if alpha < self.RESTART_BELOW:
            # the line search found no descent along the primal-dual direction: start the dual
            # variable again from its consistent value, i.e. take the next step with the primal Jacobian
            self.w = None
            return
        g, unit, tau_y, r, dr = self._state  # g: the strain-rate vector gp = s grad q
        dg = self.disc.metric.stretch_face * (self.disc.G @ du).reshape(g.shape)
        target = tau_y * r * (g + dg) + dr / r * self.w * np.einsum("kf,kf->f", unit, dg)
        self.w = _onto_yield_disc(self.w + alpha * (target - self.w), tau_y)


def _onto_yield_disc(w, tau_y):
    """The face vectors ``w`` projected onto ``|w| <= tau_y`` (the admissible stresses)."""
    return w * np.minimum(1.0, tau_y / np.maximum(np.linalg.norm(w, axis=0), 1e-300))
