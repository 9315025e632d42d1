"""The regularisation-free ("exact") solve of a yield-stress law: the method of multipliers with
semismooth Newton (docs/numerics.md, "Exact yield stress"; docs/physics.md section 4).

``rheology.regularization.kind: none`` on a :class:`~rheoflow.rheology.base.YieldStressLaw` selects it, on the
discretisation ``solver.discretization`` names.
The discrete problem is the one every solve discretises (:mod:`rheoflow.solvers.operators`), with the
face flux of the exact law: per face a strain-rate vector ``d`` and a stress vector ``lam`` with

    sum_f D A n.lam + force = 0                                  (equilibrium, per cell),
    d = g(u)                                                     (the face gradient),
    lam = (tau_y + eta_rate(|d|) |d|) d/|d|  if d != 0,   |lam| <= tau_y  if d = 0   (the law).

Rigid faces carry ``d = 0`` exactly, which no regularisation can. With a per-face penalty ``r`` the law
is the proximal map ``lam = Pi(lam + r d)``,

    Pi(q) = q                          if |q| <= tau_y,
    Pi(q) = (tau_y + eta_rate(s) s) q/|q|,   tau_y + eta_rate(s) s + r s = |q|,  otherwise,

and ``d = (q - Pi(q))/r``. The method of multipliers (Hestenes 1969; Glowinski & Le Tallec,
Augmented Lagrangian and Operator-Splitting Methods, SIAM 1989, ALG1) alternates

0. path following (:func:`path_following`): regularised Newton (Bercovier-Engelman, primal-dual
   linearisation) with eps falling 100-fold per level until its O(eps) error is below ``rtol``; its
   face stress is the first multiplier;
1. ``u``: solve ``sum_f D A n.Pi(lam_k + r g(u)) + force = 0`` by semismooth Newton (the map is
   piecewise smooth; its generalised Jacobian is ``I`` on rigid faces and
   ``sigma' uu^T + (sigma/|q|)(I - uu^T)`` on yielded ones) with the line search of
   :mod:`rheoflow.solvers.newton`, from the velocity whose gradient best matches the last ``d``;
2. ``lam_{k+1} = Pi(lam_k + r g(u))``, ``d = (q - lam_{k+1})/r``, mixed by Anderson acceleration.

Converged when the Newton residual and the compatibility defect ``|w r (g - d)|`` (zero exactly at the
solution), both relative to ``|R(u=0)|`` (the driving forces), are below ``rtol``. On the 1-D scenes the
stress is unique and one or a few updates suffice.

In 2-D the FV face gradient is not the gradient of a discrete energy and its limit has no compact rigid
zone (docs/numerics.md). ``solver.discretization: p1_dual`` (:func:`dual_mesh_of`) discretises the
problem instead by P1 elements on the dual triangulation (:mod:`rheoflow.solvers.dual_mesh`), a convex
minimisation, and solves it by the same steps from rest without path following: the penalty's scale runs
down :data:`DUAL_SCALES` (1e-2 ... 1e-9 sqrt(g/d)), one update each (each level a Huber regularisation
about the last multiplier), then updates at the last until the defect is below ``rtol`` or the velocity
has settled with the yielded set fixed (to ``rtol``, or where it stalls beneath :data:`SETTLE_FLOOR`, the
last penalty's round-off; the defect left is then the non-unique stress of rigid zones); the u-steps by
:class:`~rheoflow.solvers.newton.Newton` with the energy line search, a stalled one at the last penalty
retried at a milder one (:data:`BACKOFF`). Where that fails the run is unconverged:
no other discretisation's answer stands in for it. ``fv`` (the default) answers by the FV path following
below, polished by multiplier updates where they converge: regularised Newton to the
vanishing-regularisation limit, whose rigid faces are those whose strain rate scales with eps.

Cylindrical scenes (docs/physics.md 4b): both operators carry the strain rate ``gd = r grad omega`` of the
unknown ``omega = u/r`` (:func:`strain_stretch`), so ``lam`` is the physical stress and the same proximal
map applies: the annulus on :class:`FaceFluxes`, the split-bottom cell on the dual mesh in ``(r, z)``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..rheology.base import YieldStressLaw
from .discrete import DiscreteSystem

_TINY = 1e-300
PATH_SCALES = tuple(10.0**-k for k in range(1, 17, 2))
"""Regularisation scales of the path following, in units of sqrt(g/d) (1e-1 ... 1e-15)."""
SCALING_CUT = 0.1
"""A face whose strain rate fell below this fraction while eps fell 100-fold is rigid in the limit."""
STALL = 0.7
"""Multiplier updates that shrink the defect by less than this factor have stalled."""
PENALTY_SCALE = 1e-1
"""Strain-rate scale ``tau_y/r`` of the penalty, in units of sqrt(g/d)."""
DUAL_SCALES = (1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
"""The penalty's strain-rate scales on the dual mesh (2-D), in sqrt(g/d): one multiplier update each,
then updates at the last. Measured on the heap 72 x 80 (Newton iterations in all): 100-fold steps 69,
tenfold 52, this 52 with the fewest at the first drops; starting at 1e-3 53. Below 1e-9 the penalty's
round-off (``r |g|`` beside ``tau_y``) shows in u (1e-11: Q moves by 5e-6)."""
DEFECT_FLOOR = 1e-9
"""A defect that stops halving beneath this (relative) is at its round-off floor: accepted, and said."""
WAYPOINT_REDUCTION = 0.5
"""A way-point level of the dual mesh's descent (every penalty before the last) ends at ``level_rtol`` or
at this fraction of the residual it started from, whichever is lower (never beneath the round-off floor).
At ``level_rtol`` alone the heap of the plugin power law with a yield stress (index n = 0.5, P1 72 x 80)
started every way-point beneath 0.1 and took no step on them, so the last penalty's Newton took 140
iterations from 4e-2 (144 in all; 36 with this); Bingham 98 -> 53; mu(I) at 20.95 ... 32.5 deg unchanged
but at 21.0 deg (138 -> 115). With 0.1 here: Bingham 34, mu(I) at 21.0 deg 155."""
BACKOFF, BACKOFFS = 10.0, 3
"""A stalled u-solve at the last penalty of the dual mesh's descent is retried with the same multiplier at a
penalty ``BACKOFF`` times milder (strain-rate scale ``BACKOFF`` times larger), at most ``BACKOFFS`` times
(:meth:`_Updates._solve_last`; the result's ``penalty_scale`` is the one that answered). The Bingham heap at
30 deg (72 x 80) stalled at 1e-9 sqrt(g/d) at a relative residual of 4e-3 for 1000 iterations at every
rtol; backed off once, to 1e-8, it converges in 98-102 iterations in all, Q* the eps -> 0 limit's to
1e-11."""
BACKOFF_WINDOW = 25
"""Newton iterations at the last penalty without the best residual halving that count as a stall there.
With 15 the mu(I) heap at 21.0 deg, 144 x 160, rtol 1e-12 backed off twice, to 1e-7, whose updates ran
out (its 1e-9 solve converges after a long plateau: 179 iterations in all); with 40 it backed off once
and ran out of the 200 Newton iterations; 25 backs off once (193 in all, Q* 7e-7 from the 1e-9 answer).
The Bingham heap at 30 deg: 90, 100, 115 iterations with 15, 25, 40."""
MAX_UPDATES = 10  # multiplier updates at most (they converge in 1-5 where they converge at all)
ANDERSON_DEPTH = 5


def check_exact(problem) -> None:
    """Refuse, in one line, a problem the exact solve cannot answer (exit 2)."""
    refuse_inexact(problem.rheology.name, isinstance(problem.rheology, YieldStressLaw), bool(problem.equations))


def refuse_inexact(law: str, split: bool, coupled: bool) -> None:
    """The exact solve answers a law ``split`` as a yield stress plus a bounded viscous part
    (:class:`~rheoflow.rheology.base.YieldStressLaw`) without fields of its own (not ``coupled``);
    checked at validation (:meth:`rheoflow.solvers.fipy_steady.FipySteady.check_config`) and by the solve."""
    how = "; give rheology.regularization.kind (e.g. bercovier_engelman) instead"
    if not split:
        raise ConfigError(f"rheology.regularization.kind: none: {law} is not split as a yield stress plus "
                          f"a bounded viscous part (its viscosity diverges at rest without a yield stress), so "
                          f"it has no exact rigid-zone solve{how}")
    if coupled:
        raise ConfigError(f"rheology.regularization.kind: none: {law} adds fields of its own and the exact "
                          f"solve handles local laws only{how}")


@dataclass
class Multiplier:
    """One level of the method: the penalty ``r`` and the multiplier ``lam`` per face, for ``law``."""

    law: object
    r: np.ndarray
    lam: np.ndarray
    scale: float  # the strain-rate scale tau_y/r [1/s], for the record


def strain_stretch(disc):
    """Per face the factor ``s`` of the strain-rate vector ``s g`` of the unknown's gradient ``g``
    (:class:`~rheoflow.solvers.operators.Metric`): 1 in Cartesian coordinates, ``r`` in cylindrical ones,
    where the unknown is ``omega = u/r`` and ``s g = r d omega/dr = du/dr - u/r``, the azimuthal shear rate
    (docs/physics.md section 11)."""
    return disc.metric.stretch_face


class FaceFluxes:
    """The FV face gradient of a :class:`~rheoflow.solvers.operators.Discretization` as the operator of
    :class:`ProximalSystem` (the 1-D scenes): per face the strain-rate vector ``d = s g`` (``s`` of
    :func:`strain_stretch`: the Cartesian gradient, or the annulus's ``r d omega/dr``), balance
    ``sum_f D (A w/s) n.lam + force`` (and a Robin side's ``-robin u``), ``A w/s`` the face weight of the
    stress (``A r^2`` in cylindrical coordinates: the torque ``r^2 tau`` is what each face carries), so that
    ``lam`` is the law's stress and ``|lam| <= tau_y`` its yield criterion in every coordinate system.
    In 1-D the balance is minus the gradient of the discrete energy ``sum_f (A w/s^2) h_f [Phi(|d|) +
    tau_y |d|] - force.u``, ``h_f`` the distance of the face's cell centres (the annulus: ``A r_f h_f``,
    i.e. ``int [Phi + tau_y |gd|] r dr``; physics.md 4b); ``weights`` (``A w/s``) only scale the
    compatibility defect here (the 1-D route does not search on the energy: not ``variational``).
    :class:`~rheoflow.solvers.dual_mesh.DualMesh` is the 2-D one, with the same interface."""

    variational = False  # the 2-D FV balance is no energy's gradient; the 1-D route does not search on one

    def __init__(self, disc):
        self.disc = disc
        s = strain_stretch(disc)
        self.stretch = s
        # the axis face of a cylindrical grid (r = 0) carries no flux (w = r^3): weight 0, not 0/0
        self.weights = np.divide(disc.areas, s, out=np.zeros_like(disc.areas), where=s > 0)
        self.pressure, self.g_wall = disc.face_pressure, s * disc.g_wall
        self.n_cells, self.dim = disc.n_cells, disc.dim
        self.incidence = abs(disc.D)

    def gradient(self, u):
        return self.stretch * self.disc.face_gradient(u)

    def divergence(self, lam):
        d = self.disc
        return d.D @ (self.weights * np.einsum("kf,kf->f", d.normals, lam))

    def balance(self, u, lam):
        R = self.divergence(lam) + self.disc.force
        return R - self.disc.robin * u if self.disc.has_robin else R

    def jacobian(self, r, iso, aniso, unit):
        """``d balance / d u`` for ``d lam/d d = r (iso I + aniso unit unit^T)`` per face (the stretch
        ``s`` of ``d = s g`` cancels against the stress weight ``A w/s``)."""
        import scipy.sparse as sp

        d = self.disc
        un = np.einsum("kf,kf->f", unit, d.normals)
        J = d.flux_jacobian.assemble(d.areas * r * (iso * d.normals + aniso * un * unit))
        return (J - sp.diags(d.robin)).tocsc() if d.has_robin else J

    def cell_shear_rate(self, u, strain, law):
        return self.disc.cell_shear_rate(u, law)

    def rigid_velocity(self, u, strain):
        """``u`` with each rigid zone at its one value (:func:`~rheoflow.solvers.dual_mesh.
        rigid_zones_at_rest`): the cells either side of a face with ``d = 0`` share their value, a wall
        face's cell the wall's (the annulus beyond its yield radius: ``omega = 0`` exactly, at rest)."""
        from .dual_mesh import rigid_zones_at_rest

        d, nc = self.disc, self.n_cells
        D = d.D.tocoo()
        first, second = np.zeros(d.n_faces, int), np.arange(d.n_faces) + nc  # a boundary face: its wall point
        first[D.col[D.data > 0]] = D.row[D.data > 0]  # the face's first cell (+1), its second (-1)
        second[D.col[D.data < 0]] = D.row[D.data < 0]
        other = np.where(d.dirichlet | (second >= nc), np.where(d.dirichlet, second, first), second)
        rigid = np.linalg.norm(strain, axis=0) == 0
        values = np.concatenate([np.full(nc, np.nan), np.where(d.dirichlet, d.wall_value, np.nan)])
        return rigid_zones_at_rest(u, np.stack([first, other], axis=1)[rigid], values)

    def floor(self, u, r) -> float:
        d = self.disc
        spread = abs(d.Gn) @ np.abs(u) + np.abs(d.gn_wall)
        return float(np.finfo(float).eps * np.linalg.norm(abs(d.D) @ (d.areas * r * spread)))


class ProximalSystem(DiscreteSystem):
    """The u-equation of step 1 for a :class:`Multiplier` level: what :class:`~rheoflow.solvers.newton.
    Newton` and :func:`~rheoflow.solvers.continuation.continuation` need (``residual``,
    ``residual_and_jacobian``, ``residual_floor``, ``reference_norm``), on an operator ``op``
    (:class:`FaceFluxes` or :class:`~rheoflow.solvers.dual_mesh.DualMesh`): per element (face or
    triangle) a gradient ``op.gradient(u)``, and the balance ``op.balance(u, lam)``."""

    def __init__(self, op, law):
        self.op, self.law = op, law
        self.variational = op.variational  # its balance is an energy's gradient: Newton searches on it
        self.tau_y = np.maximum(law.yield_stress(op.pressure), 0.0)
        self._last = None  # (level, g, projection) of the last projection (project)
        self._lu_level = None  # the penalty whose factorisation compatible_velocity keeps

    # -- the proximal map Pi and its generalised derivative ---------------------------------------

    def strain_rate(self, excess, r, P):
        """``s > 0`` with ``eta_rate(s) s + r s = excess`` (> 0): safeguarded Newton, monotone."""
        law = self.law
        lo, hi = np.zeros_like(excess), excess / r
        s = excess / (r + law.rate_viscosity(np.zeros_like(excess), P))
        for _ in range(60):
            eta = law.rate_viscosity(s, P)
            h = eta * s + r * s - excess
            lo, hi = np.where(h <= 0, s, lo), np.where(h >= 0, s, hi)
            step = s - h / np.maximum(eta + law.rate_viscosity_derivative(s, P) * s + r, _TINY)
            new = np.where((step > lo) & (step < hi), step, 0.5 * (lo + hi))
            done = np.all(np.abs(new - s) <= 1e-15 * new + _TINY)
            s = new
            if done:
                break
        return s

    def project(self, level, g):
        """``(q, Pi(q), s, yielded)`` for ``q = lam + r g`` (the last one kept: a Newton step asks for
        the residual, the Jacobian and the energy at the same point)."""
        last = self._last
        if last is not None and last[0] is level and np.array_equal(last[1], g):
            return last[2]
        out = self._project(level, g)
        self._last = (level, g.copy(), out)
        return out

    def _project(self, level, g):
        q = level.lam + level.r * g
        mag = np.linalg.norm(q, axis=0)
        yielded = mag > self.tau_y
        s = np.zeros_like(mag)
        on = np.flatnonzero(yielded)
        if len(on):
            s[on] = self.strain_rate(mag[on] - self.tau_y[on], level.r[on], self.op.pressure[on])
        stress = np.where(yielded, mag - level.r * s, mag)  # tau_y + eta_rate s where yielded
        return q, np.where(yielded, stress / np.maximum(mag, _TINY), 1.0) * q, s, yielded

    def residual(self, u, level):
        _, lam, _, _ = self.project(level, self.op.gradient(u))
        return self.op.balance(u, lam)

    def energy(self, u, level) -> float:
        """The augmented Lagrangian minimised over ``d``, ``L(u) = sum w psi - force.u`` with
        ``psi = Phi(s) + tau_y s + (|Pi(q)|^2 - |lam|^2)/(2 r)``, whose gradient is ``-residual`` (on an
        operator whose balance is a gradient: :class:`~rheoflow.solvers.dual_mesh.DualMesh`).
        ``Phi(s) = int_0^s eta_rate(t) t dt`` the law's rate potential (:meth:`~rheoflow.rheology.base.
        YieldStressLaw.rate_potential`: closed forms for mu(I), Bingham and Drucker-Prager, else panelled
        quadrature; the single 8-point panel it replaces was 1.6e-5 off for mu(I)). It only steers the
        line search."""
        q, lam, s, yielded = self.project(level, self.op.gradient(u))
        psi = (np.einsum("kf,kf->f", lam, lam) - np.einsum("kf,kf->f", level.lam, level.lam)) / (2 * level.r)
        on = np.flatnonzero(yielded)
        if len(on):
            psi[on] += self.law.rate_potential(s[on], self.op.pressure[on]) + self.tau_y[on] * s[on]
        return float(np.sum(self.op.weights * psi) - self.op.force @ u)

    def residual_and_jacobian(self, u, level):
        q, lam, s, yielded = self.project(level, self.op.gradient(u))
        mag = np.linalg.norm(q, axis=0)
        unit = q / np.maximum(mag, _TINY)
        P = self.op.pressure
        eta = self.law.rate_viscosity(s, P)
        stiff = eta + self.law.rate_viscosity_derivative(s, P) * s  # d(eta s)/ds
        along = np.where(yielded, stiff / (stiff + level.r), 1.0)  # d|Pi|/d|q|
        across = np.where(yielded, (mag - level.r * s) / np.maximum(mag, _TINY), 1.0)  # |Pi|/|q|
        return self.op.balance(u, lam), self.op.jacobian(level.r, across, along - across, unit)

    def defect(self, u, level) -> tuple[np.ndarray, np.ndarray, float]:
        """``(lam', d, |w r (g - d)|)`` after step 2 at ``u``."""
        g = self.op.gradient(u)
        q, lam, s, yielded = self.project(level, g)
        strain = (q - lam) / level.r
        return lam, strain, float(np.linalg.norm(self.op.weights * level.r * (g - strain)))

    def compatible_velocity(self, level, strain):
        """The velocity whose gradient is closest to ``strain`` in the penalty's norm,
        ``divergence(r (g(u) - strain)) = 0`` (ALG2's velocity step without the multiplier): the start
        after a multiplier update, where ``q = lam' + r g(u)`` keeps the previous ``q`` (and so the
        previous equilibrium) as nearly as the grid allows. One linear solve, with a fixed matrix."""
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla

        op = self.op
        if self._lu_level is not level.r:
            one = np.ones_like(level.r)
            K = op.jacobian(level.r, one, 0 * one, np.zeros((op.dim, len(one))))
            if isinstance(op, FaceFluxes) and op.disc.has_robin:  # the penalty's operator alone
                K = K + sp.diags(op.disc.robin)
            self._lu = spla.splu(sp.csc_matrix(K), permc_spec="MMD_AT_PLUS_A")
            self._lu_level = level.r
        return self._lu.solve(-op.divergence(level.r * (op.g_wall - strain)))

    def residual_floor(self, u, level) -> float:
        return self.op.floor(u, level.r)

    def reference_norm(self, level) -> float:
        """|R(u=0)| without multiplier (the driving forces): every level is measured against it."""
        unloaded = Multiplier(level.law, level.r, np.zeros_like(level.lam), level.scale)
        return max(float(np.linalg.norm(self.residual(np.zeros(self.op.n_cells), unloaded))), 1e-300)

    def level(self, scale_per_s, lam=None) -> Multiplier:
        """Penalty ``r = tau_y/eps + eta_rate(eps)`` at the strain-rate scale ``eps`` [1/s]."""
        P = self.op.pressure
        r = self.tau_y / scale_per_s + self.law.rate_viscosity(np.full_like(P, scale_per_s), P)
        r = np.maximum(r, 1e-12 * max(float(r.max()), _TINY))
        return Multiplier(self.law, r, np.zeros((self.op.dim, len(P))) if lam is None else lam,
                          scale_per_s)


def _regularised(law, eps):
    import copy

    from ..rheology.regularization import Regularization

    level = copy.copy(law)
    level.regularization = Regularization("bercovier_engelman", eps)
    return level


def _add(rec, sub):
    rec.iterations += sub.iterations
    rec.linear_solves += sub.linear_solves
    rec.history += sub.history
    rec.converged, rec.message, rec.floor, rec.stalled = sub.converged, sub.message, sub.floor, sub.stalled


def face_strain(disc, u):
    """The strain-rate vectors of ``u`` at the faces: :func:`strain_stretch` times its face gradient."""
    return strain_stretch(disc) * disc.face_gradient(u)


def face_stress(disc, law, u):
    """``(g, |g|, stress)`` at the faces: the strain-rate vectors of ``u``, their magnitudes and the
    (regularised) law's stress ``eta(|g|, P) g``, the first multiplier of the updates after a regularised
    solve (path following; the transient's first exact step)."""
    g = face_strain(disc, u)
    mag = np.linalg.norm(g, axis=0)
    return g, mag, law.viscosity(mag, disc.face_pressure) * g


def path_error(change, last, size, before, largest) -> float:
    """The regularisation error of a path-following level, relative: the velocity's ``change`` over the
    last 100-fold fall of eps, times ``rho / (1 - rho)`` with ``rho`` its ratio to the ``last`` change (a
    geometric tail; ``rho`` is at least 1/100, the O(eps) rate, and the estimate is infinite where the
    changes do not fall), over the velocity's size: its current ``size`` where the limit flows, the
    ``largest`` met where the velocity falls with eps (to less than half its ``before``: the limit is rest,
    reached as ``u -> 0``). Near yield the flowing velocity is orders of magnitude below the creep of the
    first levels, and a scale of the largest ``|u|`` met then undercounts the error 1e5-fold (the FV exact
    heap at 21.0 deg: estimate 6e-10, true error of Q* 6e-5; docs/numerics.md, "Exact yield")."""
    if not math.isfinite(change):
        return math.inf
    rho = max(0.01, change / last) if last and math.isfinite(last) else 0.01
    if rho >= 1.0:
        return math.inf
    scale = largest if size < 0.5 * before else size
    return change * rho / (1.0 - rho) / max(scale, _TINY)


def path_following(system, law, x0, rtol, level_rtol, max_iterations, linear, line_search, progress):
    """Regularised Newton (Bercovier-Engelman, primal-dual linearisation) along ``eps = 1e-1, 1e-3, ...``
    sqrt(g/d) until the regularisation error (:func:`path_error`) is below ``rtol``. The rigid faces of the limit are those
    whose strain rate fell in proportion to eps over the last step (below ``SCALING_CUT`` of its previous
    value while eps fell 100-fold); flowing faces converge to a non-zero strain rate instead.

    Returns ``(u, stress, strain, record)``: face stress vectors, face strain rates with the rigid faces
    exactly 0, and the record with ``path_eps`` (the last eps [1/s]) and ``path_error``."""
    from .continuation import continuation
    from .newton import Newton, PrimalDual

    disc = system.momentum
    rate = law.material.shear_rate_scale
    newton = Newton(system, linear, line_search, PrimalDual(disc))
    x, rec, scale_u, last = x0, None, 0.0, None
    g_prev = g_before = None
    for k, eps in enumerate(PATH_SCALES):
        level = _regularised(law, eps * rate)
        tol = level_rtol if k < 2 else rtol  # the error estimate needs well-solved levels
        budget = max_iterations - (rec.iterations if rec else 0)
        x_new, sub = continuation(system, [level], x, newton, tol, tol, budget, progress)
        if rec is None:
            rec = sub
            rec.path_eps, rec.path_error = eps * rate, math.inf  # until a level converges
            rec.path_exhausted = False  # every eps solved, the estimate still above rtol (set below)
        else:
            _add(rec, sub)
        if not rec.converged:
            x = x_new
            break
        change = float(np.linalg.norm(x_new - x)) if k else math.inf
        size, before = float(np.linalg.norm(x_new)), float(np.linalg.norm(x))
        x, g_before, g_prev = x_new, g_prev, face_strain(disc, x_new)
        scale_u = max(scale_u, size)
        rec.path_eps, rec.path_error = eps * rate, path_error(change, last, size, before, scale_u)
        last = change
        if k >= 2 and rec.path_error <= rtol:
            break
    else:
        rec.message = (f"regularisation error {rec.path_error:.2e} still above rtol {rtol:g} at eps = "
                       f"{PATH_SCALES[-1]:g} sqrt(g/d)")
        rec.converged = False
        rec.path_exhausted = True  # every level solved: the multiplier updates may still reach the answer
    g, mag, stress = face_stress(disc, level, x)
    if g_before is None:
        g_before = g
    rigid = mag <= SCALING_CUT * np.linalg.norm(g_before, axis=0)
    return x, stress, np.where(rigid, 0.0, g), rec


def _support(strain, rtol, rate):
    """The triangles or faces that yield: strain rate above ``max(rtol, SUPPORT_FLOOR)`` times the larger
    of the largest one and the material's rate ``rate`` = sqrt(g/d). The solve fixes ``d`` to that
    tolerance: below it ``d`` is zero to the tolerance (a rigid triangle whose stress lies within ~rtol of
    tau_y; on the heap they sit at 1e-16 ... 1e-11 1/s, the flowing triangles above 1e-5 1/s, a static
    heap's all below 1e-14). Below :data:`SUPPORT_FLOOR` the last penalty's round-off decides, not the
    solve: there the yielded set flickered from update to update and never settled (heap 72 x 80, rtol
    1e-12: 18 updates, unconverged)."""
    mag = np.linalg.norm(strain, axis=0)
    return mag > max(rtol, SUPPORT_FLOOR) * max(mag.max(initial=0.0), rate)


SUPPORT_FLOOR = 1e-9
"""The smallest relative strain rate :func:`_support` tells from rigid (the penalty's round-off in ``d``)."""


def _rigid_zones(op, x, strain, rtol, law):
    """A converged multiplier answer with its rigid elements exact: ``d = 0`` off the support
    (:func:`_support`), and each rigid zone at its one velocity (``op.rigid_velocity``)."""
    strain = np.where(_support(strain, rtol, law.material.shear_rate_scale), strain, 0.0)
    return op.rigid_velocity(x, strain), strain


SETTLE_FLOOR = 1e-6
"""The largest relative change of ``u`` between multiplier updates that may be the last penalty's
round-off rather than convergence. The penalty ``r |g|`` beside ``tau_y`` leaves noise of 2e-9 to 6e-9 in
``u`` on the heap 72 x 80 at 1e-9 sqrt(g/d) (docs/numerics.md, "Exact yield stress"): a tolerance below
it cannot be met by the velocity, only by its stalling. The fast base-limited heap (P1, 32.5 deg, 72 x 80,
Q* = 6328) wanders by 1.4e-7 to 7e-7 from update to update over 40 updates while Q* moves by 2e-7: with
1e-7 here it ran out of updates (exit 4 at rtol <= 1e-8); still 10x below the 1e-5 that answers across
tolerances must agree to (docs/robustness.md)."""


def _settled(change, before, rtol):
    """How the velocity at a fixed yielded set has settled between multiplier updates: ``"rtol"`` where
    its relative ``change`` is within ``rtol``; ``"floor"`` where it stopped falling (above half the
    ``before`` change) beneath :data:`SETTLE_FLOOR`, the round-off of the last penalty; else ``""``."""
    if change <= rtol:
        return "rtol"
    if change <= SETTLE_FLOOR and change > 0.5 * before:
        return "floor"
    return ""


def multiplier_polish(prox, law, x, stress, rtol, max_iterations, linear, line_search, progress, rec,
                      scales=(PENALTY_SCALE,), level_rtol=None):
    """Multiplier updates on ``prox`` (a :class:`ProximalSystem`) from ``x`` and the multiplier ``stress``
    until the defect is below ``rtol``; the penalty's strain-rate scale runs through ``scales`` (in
    sqrt(g/d)), one update per scale, and stays at the last (the method of multipliers with increasing
    penalty: the first levels are Huber regularisations of falling scale, each about its multiplier),
    those before the last solved to ``level_rtol`` only (or to :data:`WAYPOINT_REDUCTION` of the residual
    they start from, where that is lower). Returns ``(u, lam, d, record)`` (the record of
    the updates only; :class:`_Updates` runs them)."""
    return _Updates(prox, law, rtol, max_iterations, linear, line_search, progress, rec, scales,
                    level_rtol).run(x, stress)


class _Updates:
    """The loop of :func:`multiplier_polish`: a u-solve per level, then the stopping tests
    (:meth:`_stops`), the next level (:meth:`_next`: a larger penalty on the way down, Anderson-mixed
    multipliers at the last) and the u-start of the next solve (:meth:`_restart`)."""

    def __init__(self, prox, law, rtol, max_iterations, linear, line_search, progress, rec, scales, level_rtol):
        self.prox, self.law, self.rtol, self.scales, self.rec = prox, law, rtol, scales, rec
        self.max_iterations, self.linear, self.line_search, self.progress = max_iterations, linear, line_search, progress
        self.rate = law.material.shear_rate_scale
        self.variational = prox.variational  # its balance is an energy's gradient
        self.loose = rtol if len(scales) == 1 or level_rtol is None else max(rtol, level_rtol)  # way-points'
        self.history = []  # Anderson mixing of the multiplier updates (Walker & Ni 2011), at the last penalty
        self.previous, self.settled, self.change = math.inf, None, math.inf
        self.backoffs = 0  # milder penalties taken at the last (_solve_last)

    def _solve(self, x, level, tol, window=None):
        """The u-equation of ``level`` from ``x`` to ``tol``, its cost added to the record; with ``window``,
        ended (``stalled``) after that many Newton iterations without the best residual halving."""
        from .continuation import continuation
        from .newton import Newton

        prox = self.prox
        if tol > self.rtol:  # a way-point: solved loosely, but never accepted where it starts unless
            # that start is round-off (a cell turning as one rigid body: 4e-15 of the driving forces)
            start = WAYPOINT_REDUCTION * float(np.linalg.norm(prox.residual(x, level)))
            tol = max(min(tol, max(start, prox.residual_floor(x, level)) / self.ref), self.rtol)
        iteration = Newton(prox, self.linear, self.line_search)  # on the dual mesh: the energy search
        x, sub = continuation(prox, [level], x, iteration, tol, tol,
                              self.max_iterations - self.rec.iterations - self.out.iterations, self.progress,
                              stall_window=window)
        _add(self.out, sub)
        lam, strain, defect = prox.defect(x, level)
        self.out.defect = defect / self.ref
        return x, lam, strain

    def run(self, x, stress):
        from .continuation import Record

        out = self.out = Record()
        level = self.prox.level(self.scales[0] * self.rate, stress)
        self.ref = self.prox.reference_norm(level)
        x, lam, strain = self._solve(x, level, self.loose)
        out.multiplier_updates, out.settled = 0, False
        self.current = level.lam
        tight = self.loose <= self.rtol  # the u-equation solved to rtol, not as a way-point
        # a small defect answers only beside a u-equation solved to rtol: at a way-point's loose
        # tolerance the multiplier may barely move while u is far from balance (a plugin power law
        # heap, P1: defect 4e-13 at relative residual 4e-2, Q* 0.24 % off)
        while out.converged and (not tight or out.defect > self.rtol or not out.multiplier_updates):
            # one update at least: the d-compatible restart makes rigid zones exactly rigid
            final = out.multiplier_updates >= len(self.scales) - 1  # at the last penalty
            if self._stops(x, strain, final):
                break
            level = self._next(level, lam, final)
            x = self._restart(x, level, strain, final)
            if final and len(self.scales) > 1:
                level, x, lam, strain = self._solve_last(x, level)
            else:
                x, lam, strain = self._solve(x, level, self.rtol if final else self.loose)  # a way-point: loosely
            tight = final or self.loose <= self.rtol
            out.multiplier_updates += 1
        out.penalty_scale = level.scale / self.rate
        return x, lam, strain, out

    def _solve_last(self, x, level):
        """A u-solve at the last penalty of a descent, to rtol. Where it stalls (its residual no longer
        halving over :data:`BACKOFF_WINDOW` iterations, or two failed line searches), the same multiplier
        at a penalty :data:`BACKOFF` times milder, from the same start, up to :data:`BACKOFFS` times: the
        method of multipliers converges at any penalty, and the largest ones make the u-equation too
        stiff for the arithmetic. Returns ``(level, u, lam, d)`` (the level solved)."""
        x_new, lam, strain = self._solve(x, level, self.rtol, BACKOFF_WINDOW)
        while not self.out.converged and self.out.stalled and self.backoffs < BACKOFFS:
            self.backoffs += 1
            level = self.prox.level(level.scale * BACKOFF, level.lam)
            self.history = []  # Anderson's differences belong to the stiffer penalty's fixed-point map
            self.out.converged, self.out.message = True, ""
            x_new, lam, strain = self._solve(x, level, self.rtol, BACKOFF_WINDOW)
        return level, x_new, lam, strain

    def _stops(self, x, strain, final) -> bool:
        """True where the updates end here: settled (converged), the defect at its round-off floor
        (converged), or stalled / out of budget (unconverged); the record says which."""
        out, rtol = self.out, self.rtol
        if final and self._settles(x, strain):
            return True
        if final and out.defect <= DEFECT_FLOOR and out.defect > 0.5 * self.previous:
            out.floor_limited = True
            out.message = (f"compatibility defect {out.defect:.2e} stalled at its round-off floor, above rtol "
                           f"{rtol:g}")
            return True
        stalled = final and not self.variational and out.defect > STALL * self.previous  # (FV: the tail)
        if (out.multiplier_updates >= MAX_UPDATES + len(self.scales) - 1
                or self.rec.iterations + out.iterations >= self.max_iterations or stalled):
            out.converged = False
            out.message = (f"multiplier updates stalled after {out.multiplier_updates} (compatibility defect "
                           f"{out.defect:.2e} above rtol {rtol:g})")
            return True
        return False

    def _settles(self, x, strain) -> bool:
        """At the last penalty: True where the velocity has settled with the yielded set fixed over the
        last update (:func:`_settled`); the defect left is then the rigid zones' stress, not unique."""
        out, rtol = self.out, self.rtol
        support = _support(strain, rtol, self.rate)
        if self.settled is not None and np.array_equal(support, self.settled[1]):
            change = float(np.linalg.norm(x - self.settled[0]) / max(np.linalg.norm(x), _TINY))
            verdict = _settled(change, self.change, rtol)
            self.change = change
            if verdict:
                out.settled = True
                out.floor_limited = verdict == "floor"
                out.message = (f"velocity settled to {change:.1e} relative "
                               + (f"(rtol {rtol:g}) " if verdict == "rtol" else
                                  f"(the last penalty's round-off floor, above rtol {rtol:g}) ")
                               + f"and yielded set fixed over the last update (compatibility defect "
                                 f"{out.defect:.2e}: the stress of rigid zones, not unique)")
                return True
        else:
            self.change = math.inf  # the yielded set moved: the velocity's change is no floor
        self.settled = (x.copy(), support)
        return False

    def _next(self, level, lam, final):
        """The next level: on the way down the next, larger penalty about the updated multiplier; at the
        last penalty the Anderson-mixed multiplier."""
        if not final:
            self.current = lam
            return self.prox.level(self.scales[self.out.multiplier_updates + 1] * self.rate, lam)
        self.previous = self.out.defect
        current = self.current
        self.history = (self.history + [(current.ravel().copy(), (lam - current).ravel())])[-(ANDERSON_DEPTH + 1):]
        nxt, history = lam.ravel(), self.history
        if len(history) > 1:
            dX = np.array([b[0] - a[0] for a, b in zip(history, history[1:])]).T
            dF = np.array([b[1] - a[1] for a, b in zip(history, history[1:])]).T
            gamma, *_ = np.linalg.lstsq(dF, history[-1][1], rcond=None)
            nxt = history[-1][0] + history[-1][1] - (dX + dF) @ gamma
        self.current = nxt.reshape(lam.shape)
        return Multiplier(self.law, level.r, self.current, level.scale)

    def _restart(self, x, level, strain, final):
        """The u-start of the next solve: the velocity compatible with ``d``, unless the grid cannot match
        ``d`` (two walls fix the integral of the gradient) and ``x`` balances the new level better. Only
        at a fixed penalty (one factorisation serves every update); on the dual mesh's way down it costs
        more Newton steps than it saves (heap 72 x 80: 101 vs 93)."""
        if not (final or len(self.scales) == 1):
            return x
        prox = self.prox
        compatible = prox.compatible_velocity(level, strain)
        self.out.linear_solves += 1
        if np.linalg.norm(prox.residual(compatible, level)) <= np.linalg.norm(prox.residual(x, level)):
            return compatible
        return x


def solve_exact(system, law, x0, rtol, level_rtol, max_iterations, linear=None, line_search=True,
                progress=None, discretization="fv"):
    """The exact discrete solution on ``discretization`` (``solver.discretization``), never another's:

    - ``fv``: path following to the vanishing-regularisation limit, then multiplier updates that make it
      the exact discrete solution where they converge (``method = "multipliers"``); where they stall (the
      2-D heap), the path-following limit of the same FV problem is the answer (``method = "path
      following"``), its rigid faces found by their strain rate scaling with eps;
    - ``p1_dual``: multiplier updates on the dual triangulation from rest (:data:`DUAL_SCALES`); where
      they fail the record is unconverged, its message naming the P1 failure.

    Returns ``(u, lam, d, record)``; the record as
    :func:`~rheoflow.solvers.continuation.continuation`'s (iterations and residuals of the answer kept;
    ``linear_solves`` counts all the work), with ``method``, ``path_eps``, ``path_error``,
    ``penalty_scale``, ``multiplier_updates``, ``multiplier_iterations`` and the last relative ``defect`` (None without
    updates)."""
    # a viscous part may be unbounded at rest (a power law of index n < 1): it is evaluated on rigid faces
    # too and discarded there (np.where), so its infinities are expected, not reported
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        u, lam, d, rec = _solve_exact(system, law, x0, rtol, level_rtol, max_iterations, linear, line_search,
                                      progress, discretization)
    # each level's continuation names the budget it was left; the run's is the whole of max_iterations
    rec.message = re.sub(r"no convergence in \d+ Newton iterations",
                         f"no convergence in {max_iterations} Newton iterations in all", rec.message)
    return u, lam, d, rec


def dual_mesh_of(disc):
    """The :class:`~rheoflow.solvers.dual_mesh.DualMesh` of ``disc``'s problem (built once, kept on
    ``disc``); a :class:`~rheoflow.errors.ConfigError` where it does not apply (1-D, stress or Robin
    sides), naming why."""
    from .dual_mesh import DualMesh, unsupported

    if "_dual_mesh" not in disc.__dict__:
        why = unsupported(disc.problem)
        if why:
            raise ConfigError(f"solver.discretization: p1_dual cannot take this scene: {why}; use fv")
        disc.__dict__["_dual_mesh"] = DualMesh(disc.problem)
    return disc.__dict__["_dual_mesh"]


def _solve_exact(system, law, x0, rtol, level_rtol, max_iterations, linear, line_search, progress,
                 discretization):
    from .continuation import Record

    if discretization == "p1_dual":  # the convex discrete problem on the dual triangulation, from its own start
        op = dual_mesh_of(system.momentum)
        prox = ProximalSystem(op, law)
        x, lam, d, rec = multiplier_polish(prox, law, x0, np.zeros((op.dim, op.n_elements)), rtol,
                                           max_iterations, linear, line_search, progress, Record(),
                                           scales=DUAL_SCALES, level_rtol=level_rtol)
        rec.multiplier_iterations, rec.path_eps, rec.path_error = rec.iterations, 0.0, 0.0
        rec.method = "multipliers"
        if rec.converged:
            x, d = _rigid_zones(op, x, d, rtol, law)  # a static heap: u = 0
        else:  # no other discretisation's answer in its place: the run ends unconverged, and says why
            rec.message = f"p1_dual multipliers: {rec.message}"
        return x, lam, d, rec
    u, stress, strain, rec = path_following(system, law, x0, rtol, level_rtol, max_iterations, linear,
                                            line_search, progress)
    rec.method, rec.multiplier_updates, rec.defect, rec.multiplier_iterations = "path following", 0, None, 0
    rec.penalty_scale = PENALTY_SCALE  # the FV multipliers' penalty, in sqrt(g/d)
    exhausted = not rec.converged and rec.path_exhausted
    if not rec.converged and not exhausted:  # a level that did not converge: no limit to start from
        return u, stress, strain, rec
    if exhausted:  # every eps solved, the limit's error estimate above rtol (a limit slower than O(eps):
        rec.converged, path_message = True, rec.message  # the Bingham split-bottom cell at rtol 1e-10)
    prox = ProximalSystem(FaceFluxes(system.momentum), law)
    x, lam, d, polish = multiplier_polish(prox, law, u, stress, rtol, max_iterations, linear, line_search,
                                          progress, rec)
    rec.linear_solves += polish.linear_solves  # the work, whichever answer is kept
    rec.multiplier_updates, rec.defect = polish.multiplier_updates, polish.defect
    rec.multiplier_iterations = polish.iterations
    if polish.converged:
        rec.iterations += polish.iterations
        rec.history += polish.history
        rec.method, rec.message, rec.floor_limited = "multipliers", polish.message, polish.floor_limited
        # as on the dual mesh: a face whose d is below the solve's tolerance is rigid (a face stress at
        # tau_y to round-off: d ~ 1e-16 1/s), and the cells its rigid faces join share one value
        x, d = _rigid_zones(prox.op, x, d, rtol, law)
        return x, lam, d, rec
    if exhausted:  # neither reached rtol: unconverged, both said
        rec.converged = False
        rec.message = f"{path_message}, and the multiplier updates after it: {polish.message}"
        return u, stress, strain, rec
    # the vanishing-regularisation limit of the same FV problem: its answer, the polish's failure said
    rec.message = (f"exact limit by path following to eps = {rec.path_eps:.3g} 1/s (regularisation "
                   f"error {rec.path_error:.1e}); {polish.message}")
    return u, stress, strain, rec


def exact_cell_fields(problem, disc, u, lam, strain, discretization="fv") -> dict:
    """Cell fields (FiPy order) of an exact solution: a cell is yielded where an element at it (a face of
    the cell; a triangle at its node on the dual mesh) carries a strain rate (``d != 0``), and only there
    has a shear rate (the FV cell's Green-Gauss one; the weighted mean ``|d|`` of its triangles) and the
    law's stress; a rigid cell has shear rate exactly 0, infinite viscosity and the mean ``|lam|`` of its
    elements as stress (one admissible stress, ``<= tau_y``: the rigid stress is not unique)."""
    from .results import cell_fields

    law = problem.rheology
    op = dual_mesh_of(disc) if discretization == "p1_dual" else FaceFluxes(disc)
    incidence = op.incidence
    moving = incidence @ (np.linalg.norm(strain, axis=0) > 0).astype(float) > 0
    rate = np.where(moving, op.cell_shear_rate(u, strain, law), 0.0)
    P = disc.cell_pressure
    rigid_stress = (incidence @ np.linalg.norm(lam, axis=0)) / np.maximum(incidence @ np.ones(lam.shape[1]), 1)
    flowing_stress = law.yield_stress(P) + law.rate_viscosity(rate, P) * rate
    stress = np.where(moving, flowing_stress, np.minimum(rigid_stress, law.yield_stress(P)))
    fields = cell_fields(problem, disc.to_velocity(u), rate, P, shear_stress=stress)
    fields["yielded"] = moving.astype(np.int8)
    return fields
