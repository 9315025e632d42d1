"""The equation of a field a law adds, discretised: the interface :class:`~rheoflow.solvers.system.System`
assembles (docs/plugins.md, "A law with a field of its own").

A built-in law declares its field solver-free (:mod:`rheoflow.rheology.fields`) and the core builds
the discrete equation from that (:func:`rheoflow.solvers.system.discretised`); a plugin law may return
its own subclass of :class:`FieldEquation` instead (importable from :mod:`rheoflow.solvers.system` too).
"""
from __future__ import annotations

from abc import abstractmethod

import numpy as np

from ..problem import FieldSpec, Problem
from ..rheology.fields import FieldDeclaration
from .operators import Discretization


class FieldEquation(FieldDeclaration):
    """The equation of a field a law adds to the problem (e.g. a nonlocal fluidity).

    Built from a law's declaration (:func:`rheoflow.solvers.system.discretised`), or returned by a plugin
    law from :meth:`Rheology.extra_fields` directly. The residual is per cell (integrated
    over the cell like the momentum residual) and the Jacobian is given per unknown field it depends
    on, as sparse blocks ``d R_self / d q_name`` of shape (n_cells, n_cells)."""

    spec: FieldSpec

    def discretization(self, problem: Problem) -> Discretization:
        """The operators of this field on ``problem``'s mesh (default: :meth:`Discretization.build`
        with this field's boundary conditions); its face values enter the coupled viscosity."""
        return Discretization.build(problem, self.spec)

    def cell_shear_rate(self, system: "System", q: np.ndarray) -> np.ndarray | None:
        """The cell shear rate this equation uses, if it is not the momentum's Green-Gauss one: the
        result's fields (shear rate, stress, friction, yielded) then use it too, so that they agree
        with the equation (None: the default)."""
        return None

    def initial(self, system: "System", state: dict) -> np.ndarray:
        """Starting values (default zero), given the starting state of the fields before it (an
        equation may replace ``state["u"]`` there, e.g. a zero velocity by one consistent with its field)."""
        return np.zeros(system.n_cells)

    @abstractmethod
    def residual_and_jacobian(self, system: "System", state: dict, law) -> tuple[np.ndarray, dict]:
        """``(R, {field name: d R / d field})`` at ``state`` (``{name: unknown cell values}``)."""

    def residual(self, system: "System", state: dict, law) -> np.ndarray:
        return self.residual_and_jacobian(system, state, law)[0]

    def scale(self, system: "System", state: dict, law) -> float:
        """The residual a relative error of one in this field would make (``|diag J| max|field|``, or
        ``|diag J|`` while the field is zero): convergence of its rows is measured relative to it."""
        _, blocks = self.residual_and_jacobian(system, state, law)
        diagonal = np.linalg.norm(blocks[self.spec.name].diagonal())
        size = np.max(np.abs(state[self.spec.name]), initial=0.0)
        return max(diagonal * (size if size > 0 else 1.0), 1e-300)
