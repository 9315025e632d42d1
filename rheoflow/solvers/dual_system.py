"""The regularised problem on the dual-mesh P1 discretisation (``solver.discretization: p1_dual``).

The same P1 elements on the dual triangulation of the grid's cell centres as the exact solve
(:mod:`rheoflow.solvers.dual_mesh`; docs/numerics.md, "Exact yield stress", and physics.md 4b) carry
the law's regularised stress instead of a multiplier: per triangle ``T`` the strain-rate vector
``g_T`` (``r_T grad omega_T`` in (r, z)), the stress ``lam_T = eta_eps(|g_T|, P_T) g_T`` and the nodal
balance ``-sum_T w_T b_T^T lam_T + f V = 0``, the stationarity of the convex energy
``sum_T w_T Phi_eps(|g_T|) - f.u`` of a law whose stress rises with the rate. Its Jacobian is the
operator's ``sum_T w_T b_T^T (eta I + eta' |g| e e^T) b_T`` (``e = g/|g|``), assembled through the
dual mesh's fixed maps. The unknowns are the FV grid's cell values, so every observable reads them
as on the FV discretisation; the cell shear rate is the weighted mean ``|g_T|`` of the triangles at
the cell's node. Newton (:class:`~rheoflow.solvers.newton.Newton`, primal Jacobian, residual line
search) and the continuation in eps drive it like the FV system.
"""
from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .discrete import DiscreteSystem
from .results import cell_fields, from_fipy_order

_TINY = 1e-300


class DualSystem(DiscreteSystem):
    """The discrete system of ``solver.discretization: p1_dual`` for a regularised (or yield-stress-free)
    single-field law, beside the FV ``system`` of the same grid, whose cell geometry (velocity from the
    unknown, cell pressure) the result's fields use. What :func:`~rheoflow.solvers.continuation.
    continuation` and :class:`~rheoflow.solvers.newton.Newton` need: ``residual``,
    ``residual_and_jacobian``, ``reference_norm``, ``residual_floor``, ``initial``."""

    names = ("u",)  # the unknown fields (one: the velocity)
    variational = True  # the balance is minus the gradient of energy(): Newton searches on it

    def __init__(self, system):
        from .exact import dual_mesh_of

        problem = system.problem
        if problem.equations:
            raise ConfigError(f"solver.discretization: p1_dual: {problem.rheology.name} adds fields of its own, "
                              f"which the P1 problem does not discretise; use fv")
        self.problem, self.momentum = problem, system.momentum
        self.op = dual_mesh_of(system.momentum)
        self.n_cells = self.op.n_cells

    def _stress(self, u, law):
        g = self.op.gradient(u)
        mag = np.linalg.norm(g, axis=0)
        return g, mag, law.viscosity(mag, self.op.pressure)

    def residual(self, u, law):
        g, _, eta = self._stress(u, law)
        return self.op.balance(u, eta * g)

    def residual_and_jacobian(self, u, law):
        g, mag, eta = self._stress(u, law)
        stiff = law.viscosity_derivative(mag, self.op.pressure) * mag  # d eta/d|g| |g|
        unit = g / np.maximum(mag, _TINY)
        return self.op.balance(u, eta * g), self.op.jacobian(np.ones_like(eta), eta, stiff, unit)

    def primal_dual(self):
        """The primal-dual Newton linearisation on the triangles
        (:class:`~rheoflow.solvers.primal_dual.TrianglePrimalDual`)."""
        from .primal_dual import TrianglePrimalDual

        return TrianglePrimalDual(self.op)

    def energy(self, u, law) -> float:
        """``sum_T w_T Phi(|g_T|, P_T) - f.u``, ``Phi`` the law's dissipation potential
        (:meth:`~rheoflow.rheology.base.Rheology.potential`), whose gradient is ``-residual`` (it steers
        the line search only)."""
        g = self.op.gradient(u)
        return float(self.op.weights @ law.potential(np.linalg.norm(g, axis=0), self.op.pressure) - self.op.force @ u)

    def reference_norm(self, law) -> float:
        """|R(u = 0)|_2: the driving forces (body force and wall motion), the scale of every relative residual."""
        return float(np.linalg.norm(self.residual(np.zeros(self.n_cells), law))) or 1e-300

    def residual_floor(self, u, law) -> float:
        _, _, eta = self._stress(u, law)
        return self.op.floor(u, eta)

    def initial(self, q0, law, fields=None):
        return np.zeros(self.n_cells) if q0 is None else np.asarray(q0, float)

    def fields(self, u) -> dict:
        """The cell fields of the result (problem order): the unknowns' velocity, the weighted mean
        ``|g_T|`` of each cell's triangles as its shear rate, the FV cell pressure; the stress
        criterion for ``yielded`` as on every regularised answer."""
        disc = self.momentum
        rate = self.op.cell_shear_rate(u, self.op.gradient(u), self.problem.rheology)
        out = cell_fields(self.problem, disc.to_velocity(u), rate, disc.cell_pressure)
        return {k: from_fipy_order(v, self.problem.shape) for k, v in out.items()}
