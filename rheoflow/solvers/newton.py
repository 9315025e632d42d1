"""Newton's method with a non-monotone backtracking line search: one iteration of the steady core.

At each iteration solve ``J(x) dx = -R(x)`` with the configured linear solver
(:mod:`rheoflow.solvers.linear`) and set ``x <- x + alpha dx``, with ``alpha`` halved until the Armijo
condition ``|R(x + alpha dx)| <= (1 - 1e-4 alpha) |R|_ref`` holds (Dennis & Schnabel, Numerical Methods
for Unconstrained Optimization, 1983, sect. 6.3), where ``|R|_ref`` is the largest of the last
``MEMORY`` residuals: the non-monotone rule of Grippo, Lampariello & Lucidi (SIAM J. Numer. Anal. 23,
707 (1986)). Across the kink of a non-smooth regularisation (the cap) the residual norm must rise for a
step or two on the way down; a monotone rule crawled there for hundreds of steps (Bingham film, 1600
cells: 200+ against 40). The continuation loop around it is :mod:`rheoflow.solvers.continuation`.

With a linear solver that takes a forcing term (``takes_forcing(J)``: ``cholmod_gmres``, which ``auto``
chooses for large 2-D grids), the iteration is an inexact Newton method: each full step is solved only
to the relative residual of Eisenstat and Walker's forcing term (:meth:`Newton.forcing`), the damped
phase exactly, and an inexact step that does not lower the residual is solved again exactly
(docs/numerics.md, "Linear solvers").

On the finer grids of a sequence the iteration starts from the coarser grid's dual variable
(:meth:`Newton.carry`), and on large Cartesian grids each global step after a level's first begins
with local Newton steps on the residual's support (:meth:`Newton.eliminate`,
:mod:`rheoflow.solvers.elimination`).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..rheology.base import YieldStressLaw
from .linear import LinearSolver, SuperLU

MEMORY = 8  # residuals the non-monotone line search compares against
TANGENT_STEP = 1e-3  # relative step in eps of the difference dR/d eps (Newton.predict)
PREDICT_GAIN = 0.5  # the predictor's guess is taken if its residual is below this fraction of the last answer's
P_MAX = 1.0  # the largest exponent of eps an unknown is given by the predictor (Newton.predict)


class Newton:
    """One Newton iteration on ``system`` (anything with ``residual`` and ``residual_and_jacobian``).

    ``linearization`` (default: the exact Jacobian of ``system``) supplies
    ``residual_and_jacobian(x, law)`` and is told of every accepted step through
    ``accept(dx, alpha)``, e.g. :class:`PrimalDual`."""

    unit = "Newton iterations"
    stall_reduction = 0.5
    line_search_failed = False
    """True after a step whose line search reached ``alpha < 1e-6`` without the Armijo decrease: the
    continuation ends the level unconverged (:class:`rheoflow.solvers.continuation.Verdict`)."""
    GAMMA = 0.9  # Eisenstat-Walker forcing terms, for linear solvers that accept one (forcing)
    ETA_MAX = 1e-2  # heap 576 x 640: the exact solves' step counts (0.1: one more on the finest grid, same time)

    CARRIED_FORCING = 1e-4  # the first step from a carried start (carry); heap 576 x 640, finest grid: 11 steps, as exact (1e-2: 16)

    near = False
    """True where every level starts next to its solution (a re-solve from a converged neighbour):
    then the first step may be inexact too (:meth:`forcing`)."""
    goal = 0.0
    """The residual norm the level must reach (set by the continuation; 0: unknown), for the
    safeguard against oversolving in :meth:`forcing`."""
    carried = False
    """True where the level starts from a coarser grid's answer and dual variable (:meth:`carry`): its
    first step is solved to ``CARRIED_FORCING``, not exactly (:meth:`forcing`)."""

    def __init__(self, system, linear: LinearSolver | None = None, line_search: bool = True,
                 linearization=None):
        self.system = system
        self.linear = linear or SuperLU()
        self.line_search = line_search
        self.linearization = linearization
        self._linearize = linearization.residual_and_jacobian if linearization else system.residual_and_jacobian
        self.elimination = None  # LocalElimination, where Newton.eliminate asked for it
        if getattr(system, "coupled", False):  # the predictor's tangent reuses the last step's factors
            self.linear.keep_last = self.linear.coupled = True

    def start(self, x, law) -> float:
        self.R, self.J = self._linearize(x, law)
        r = float(np.linalg.norm(self.R))
        self.recent = [r]
        self.stepped = False  # no linear solve of this level yet (Newton.predict)
        self.eta = None
        self.alpha = 1.0 if self.near else 0.0  # no full step yet: the first is solved exactly
        return r

    def carry(self, coarse: "Newton", source, target, law) -> None:
        """Start from the state of ``coarse``, the iteration that solved ``law`` on the coarser grid of
        ``source`` (grid sequencing, :func:`rheoflow.solvers.sequencing.sequenced`): its linearisation's
        dual variable, interpolated to ``target``'s grid (:meth:`PrimalDual.carry`)."""
        if self.linearization is not None and coarse.linearization is not None:
            self.carried = self.linearization.carry(coarse.linearization, source, target, law)

    def forcing(self) -> float:
        """The relative residual an inexact linear solve must reach at this step: choice 2 of
        Eisenstat & Walker (SIAM J. Sci. Comput. 17, 16 (1996)) with Kelley's safeguard (Iterative
        Methods for Linear and Nonlinear Equations, SIAM 1995, sect. 6.3),
        ``eta = GAMMA (|R_k| / |R_k-1|)^2``, not below ``GAMMA eta_prev^2`` where that exceeds 0.1,
        at most ``ETA_MAX``: loose while the residual falls slowly, tight as Newton turns quadratic;
        and, where the continuation set the level's :attr:`goal`, not below ``0.5 goal / |R_k|``, half
        the way to it (Kelley 1995, sect. 6.3: no oversolving of the last step; heap 576 x 640: 14 -> 8
        GMRES iterations there).
        Before the first full step of a level (unless :attr:`near`) and after a step the line
        search cut, 0 (an exact solve): there the direction decides where the damped iteration goes
        (heap 288 x 320, finest grid: inexact steps there took 16 Newton steps instead of 10;
        1000 x 1000: two inexact steps from the interpolated start led to 21 instead of 12). From a
        carried start (:attr:`carried`) the first step is solved to ``CARRIED_FORCING`` instead: the
        carried stress leaves no damped phase, and the direction needs no more (heap 576 x 640: the
        same 11 steps on the finest grid, no SuperLU factorisation beside the Cholesky one)."""
        if self.alpha < 1:
            self.eta = None
            return self.CARRIED_FORCING if self.carried and len(self.recent) == 1 else 0.0
        if self.eta is None or len(self.recent) < 2:
            eta = self.ETA_MAX
        else:
            eta = self.GAMMA * (self.recent[-1] / self.recent[-2]) ** 2
            if self.GAMMA * self.eta**2 > 0.1:
                eta = max(eta, self.GAMMA * self.eta**2)
            if self.goal:  # no oversolving of the last step: half the way to the goal is enough
                eta = max(eta, 0.5 * self.goal / self.recent[-1])
        self.eta = min(self.ETA_MAX, eta)
        return self.eta

    def _trial(self, x, dx, alpha, law):
        trial = self.system.advance(x, dx, alpha) if hasattr(self.system, "advance") else x + alpha * dx
        return trial, np.linalg.norm(self.system.residual(trial, law))

    def eliminate(self) -> None:
        """Start every global step after a level's first with local Newton steps on the support of the
        residual (:mod:`rheoflow.solvers.elimination`), where it applies."""
        from .elimination import LocalElimination

        if LocalElimination.applies(self.system, self.linearization):
            self.elimination = LocalElimination(self.system, self.linearization)

    def step(self, x, law):
        self.line_search_failed = False
        if self.elimination is not None and len(self.recent) > 1:
            # |R| before it stays the reference of this step's tests: elimination and step are one iteration
            x = self.elimination.run(self, x, law)
        solves, inexact = 1, hasattr(self.linear, "takes_forcing") and self.linear.takes_forcing(self.J)
        if inexact:
            self.linear.forcing = eta = self.forcing()
            inexact = eta > 0
        dx = self.linear.solve(self.J, -self.R)
        self.stepped = True
        alpha = 1.0
        r_merit = max(self.recent[-MEMORY:])  # non-monotone reference (Grippo et al. 1986)
        if hasattr(self.linear, "forcing"):
            self.linear.forcing = None  # the solver's other solves (a predictor's, a retry) are exact
        if inexact:
            # an inexact step is taken whole if it lowers the residual (monotone); otherwise the step
            # is solved again exactly and line-searched as usual: on the heap's 1000 x 1000 finest
            # grid, inexact steps the non-monotone rule accepted wandered for 27 Newton steps (12 exact)
            trial, r_trial = self._trial(x, dx, 1.0, law)
            if not self.line_search or r_trial <= (1 - 1e-4) * self.recent[-1]:
                return self._accept(trial, dx, 1.0, law, solves)
            dx = self.linear.solve(self.J, -self.R)  # exact: no forcing term
            solves += 1
        while True:
            trial, r_trial = self._trial(x, dx, alpha, law)
            if not self.line_search or r_trial <= (1 - 1e-4 * alpha) * r_merit:
                break
            if alpha < 1e-6:  # no decrease along dx: the step is taken, and the continuation told
                self.line_search_failed = True
                break
            alpha *= 0.5
        return self._accept(trial, dx, alpha, law, solves)

    def relinearize(self, x, law) -> None:
        """The residual and Jacobian at ``x`` (after an accepted step, or the local steps of
        :mod:`rheoflow.solvers.elimination`)."""
        self.R, self.J = self._linearize(x, law)

    def _accept(self, trial, dx, alpha, law, solves):
        self.alpha = alpha
        if self.linearization:
            self.linearization.accept(dx, alpha)
        self.relinearize(trial, law)
        r = float(np.linalg.norm(self.R))
        self.recent.append(r)
        return trial, r, solves

    def predict(self, x, law, target):
        """The start of the level ``target`` from the answer ``x`` of the level ``law`` (a coupled
        system's continuation, :func:`rheoflow.solvers.continuation.continuation`): a tangent predictor
        in log-log form. The tangent ``t = dx/d eps = -J^-1 dR/d eps`` (one solve with the Jacobian
        already assembled at ``x``; ``dR/d eps`` by a difference in ``eps``) gives each unknown its
        local exponent ``p = eps t / x``, and each unknown moves as the power law ``x (eps'/eps)^p``.
        In a static zone the creep velocity and the fluidity scale as ``eps`` (``p = 1``: they fall with
        it by the factor of the drop, where a linear step would cross zero), in a flowing zone they do
        not depend on it (``p = 0``); ``p`` is bounded to ``[0, P_MAX]`` and the sign of each unknown is
        kept. The guess is taken if its residual at ``target`` is below ``PREDICT_GAIN`` times that of
        ``x``, else ``x`` is.
        Returns ``(x, linear solves)``; docs/numerics.md, "Continuation"."""
        eps, new = law.regularization.eps, target.regularization.eps
        h = TANGENT_STEP * eps
        dR = (self.system.residual(x, law.with_eps(eps + h)) - self.R) / h
        # the Jacobian of the level's last step, at the iterate before x, whose factors the linear solver
        # kept: no factorisation for the tangent (heap 72 x 80, NGF: 19 -> 16 factorisations, one Newton
        # step fewer); the Jacobian at x where the solver keeps none
        again = getattr(self.linear, "solve_again", None)
        t = again(-dR) if again is not None and self.stepped else None
        if t is None:
            t = self.linear.solve(self.J, -dR)
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.clip(np.where(x != 0, eps * t / x, 0.0), 0.0, P_MAX)
        guess = x * (new / eps) ** p
        # kept only where it removes most of the residual the drop makes: on the split-bottom cell (NGF)
        # the guess raised the residual (48 x 16) or lowered it by 13 % only (120 x 48), and Newton
        # stalled from it where the last answer converges; on the heap it lowers it 16-36 times
        r_guess = np.linalg.norm(self.system.residual(guess, target))
        taken = r_guess < PREDICT_GAIN * np.linalg.norm(self.system.residual(x, target))
        return (guess if taken else x), 1


def solve_newton(system, levels, x, rtol, level_rtol, max_iterations, line_search=True,
                 linearization=None, progress=None, linear=None):
    """Newton through the continuation ``levels`` (the transient steps call it with one level)."""
    from .continuation import continuation

    return continuation(system, levels, x, Newton(system, linear, line_search, linearization),
                        rtol, level_rtol, max_iterations, progress)


# -- the primal-dual linearisation of a yield-stress law ---------------------------------------------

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
        from .sequencing import interpolate_faces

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
