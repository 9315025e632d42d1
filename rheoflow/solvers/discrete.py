"""What the one Newton (:mod:`rheoflow.solvers.newton`), its line searches and the continuation read of a
discrete system besides ``residual``, ``residual_and_jacobian``, ``reference_norm`` and
``residual_floor``: declared here with their defaults, so that no caller probes for them."""
from __future__ import annotations


class DiscreteSystem:
    """Defaults of the discrete-system interface; :class:`~rheoflow.solvers.system.System` (FV),
    :class:`~rheoflow.solvers.dual_system.DualSystem` (P1), :class:`~rheoflow.solvers.exact.ProximalSystem`
    (a multiplier level) and :class:`~rheoflow.solvers.timestepping.StepOperator` (an implicit step)."""

    coupled = False
    """Several unknown fields (a law's own): the continuation's tangent predictor runs between levels and
    the linear solver keeps the last step's factors for it."""
    variational = False
    """The balance is minus the gradient of ``energy(x, law)``: Newton searches on that energy."""

    def advance(self, x, dx, alpha):
        """``x + alpha dx`` within the unknowns' bounds (a fluidity kept positive: System)."""
        return x + alpha * dx
