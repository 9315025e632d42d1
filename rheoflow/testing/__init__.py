"""The plugin contract suite: pytest base classes a component subclasses with one line.

    from rheoflow.testing import RheologyContract

    class TestMyLaw(RheologyContract):
        name = "my_law"          # the name registered under rheoflow.rheologies

gives the law the contract tests: parameter schema round trip and rejection of bad values, vectorised
evaluation, positivity, the yield stress consistent with the viscosity and the inverse flow curve, the
optional overrides (an analytic derivative, a closed-form inverse) against rheoflow's numerical
defaults, and a smoke run on every registered geometry.
:class:`GeometryContract` and :class:`SolverContract` do the same for scenes and solvers. Needs pytest
(the ``test`` extra). See docs/plugins.md.
"""
from .geometry_contract import GeometryContract
from .rheology_contract import RheologyContract
from .solver_contract import SolverContract
from .smoke import example_params, smoke_cells, smoke_run

__all__ = ["RheologyContract", "GeometryContract", "SolverContract", "example_params", "smoke_cells", "smoke_run"]
