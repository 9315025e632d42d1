"""The ``Solver`` interface: ``solve(problem) -> Result``.

A solver has a pydantic ``Params`` model (validated from the ``solver`` config section) and turns a
:class:`~rheoflow.problem.Problem` into a :class:`~rheoflow.result.Result` carrying the cell fields of
the core contract and its convergence record. It knows no scene: outer loops (an automatic depth, an
inverse mode) are drivers (:mod:`rheoflow.drivers`) that call :meth:`Solver.solve`. A FiPy-based
backend reuses the core: :class:`~rheoflow.solvers.system.System` (residual and block Jacobian),
:mod:`~rheoflow.solvers.continuation`, :class:`~rheoflow.solvers.newton.Newton` and
:func:`~rheoflow.solvers.results.build_result` (docs/plugins.md). Register it under
``rheoflow.solvers``.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Annotated, ClassVar

import numpy as np
from pydantic import AfterValidator, BaseModel, Field

from ..problem import Problem
from ..result import Result
from ..schema import Int
from ..threads import MAX_THREADS
from .results import cell_fields  # noqa: F401  (part of the solver-writer's interface)


def _positive_cells(v):
    for n in [v] if isinstance(v, int) else (v or []):
        if n < 1:
            raise ValueError("cell counts must be positive" + ("" if isinstance(v, int) else f", got {v}"))
    return v


CellsField = Field(None, description="cells per axis (a number for 1-D, a list [n_y, n_z] for 2-D); "
                                    "the scene's default if omitted")
Cells = Annotated[Int | list[Int] | None, AfterValidator(_positive_cells)]
"""The ``cells`` parameter of a mesh-based solver: ``cells: Cells = CellsField``."""

LinearSolverField = Field("auto", description="linear solver of the Newton systems (a registered name: "
                                              "auto = saddle_lu for in-plane velocity-pressure matrices, "
                                              "block_schur from 30,000 unknowns of a symmetric velocity block; banded LU where the band is narrow "
                                              "or its work small (1-D, small 2-D grids), SuperLU otherwise, "
                                              "cholmod_gmres instead from 40,000 unknowns where cvxopt is installed; "
                                              "superlu, banded, amg, gmres_ilu, cholmod_gmres, saddle_lu, "
                                              "block_schur, or a plugin's)")
"""The ``linear_solver`` parameter of a Newton-based solver: ``linear_solver: LinearSolverName = LinearSolverField``."""


def _registered_linear_solver(name: str) -> str:
    """``name`` if a linear solver is registered under it (checked at validation, not first at the solve)."""
    from ..errors import ConfigError
    from ..registry import REGISTRIES

    try:
        REGISTRIES["linear_solver"].get(name)
    except ConfigError as exc:
        raise ValueError(str(exc)) from None
    return name


LinearSolverName = Annotated[str, AfterValidator(_registered_linear_solver)]

ThreadsField = Field(None, ge=0, le=MAX_THREADS, description="BLAS threads of the solves (rheoflow.threads); default: the "
                                             "RHEOFLOW_THREADS environment variable, else 1; 0 = the BLAS default")
"""The ``threads`` parameter of a solver: ``threads: int | None = ThreadsField``."""


class Solver(ABC):
    """A backend. Subclasses set ``Params`` and implement :meth:`solve`; the rest of the interface, which
    drivers call (:mod:`rheoflow.drivers`), has defaults (docs/plugins.md, "Writing a solver")."""

    Params: ClassVar[type[BaseModel]]
    registered_name: ClassVar[str | None] = None
    """The name it is registered under (set by :mod:`rheoflow.registry`); None for an unregistered class."""
    transient: ClassVar[bool] = False
    """True for time-marching backends: scenes hand them their mesh problem even where a cheaper
    steady reduction exists."""

    def __init__(self, params: BaseModel):
        self.params = params

    @classmethod
    def check_config(cls, config) -> None:
        """Refuse, when the config is validated, what this solver cannot do with the rest of ``config``
        (a :class:`~rheoflow.config.RunConfig`): a :class:`~rheoflow.errors.ConfigError` in one line
        naming the keys (exit 2). Called by ``validate``, so ``rheoflow validate``, ``study --dry-run``
        and ``run`` agree. Default: nothing to refuse."""

    @abstractmethod
    def solve(self, problem: Problem, initial: np.ndarray | None = None) -> Result:
        """Solve ``problem``; ``initial`` is a starting velocity [m/s] of shape ``problem.shape``."""

    def resolve(self, problem: Problem, initial: np.ndarray, previous=None, fields: dict | None = None) -> Result:
        """Solve ``problem`` from ``initial``, the converged answer of a nearby problem (the same one at
        another regularisation scale, for the law ``previous``): a backend may skip its globalisation
        (no continuation) and reuse what it knows of ``previous``'s answer. ``fields`` holds that
        answer's other unknown fields (a law's extra fields, e.g. ``{"fluidity": ...}``, each of shape
        ``problem.shape``), a start for them too. Used by the regularisation-error estimate
        (:mod:`rheoflow.drivers.regularization_error`). Default: :meth:`solve`."""
        return self.solve(problem, initial=initial)

    def discretization(self, problem: Problem) -> tuple[str, str] | None:
        """``(name, reason)``: the discretisation :meth:`solve` would answer ``problem`` on and why (an
        automatic choice resolved), as its result will record them; None for a backend with one
        discretisation. A study refuses a sweep whose cases of one law it would answer on two
        (:mod:`rheoflow.study.sweep`). Default: None."""
        return None

    def predict(self, problem: Problem, initial: np.ndarray, previous) -> Result | None:
        """A cheap first-order prediction of the answer of ``problem`` from ``initial``, the converged
        answer of the same problem for the law ``previous`` (the same law at another regularisation
        scale): the regularisation-error estimate's first try on large grids
        (:mod:`rheoflow.drivers.regularization_error`, which re-solves through :meth:`resolve` where
        this gives None or is not trusted). Default: None (no predictor)."""
        return None

    @property
    def estimates_regularization_error(self) -> bool:
        """Whether drivers estimate the regularisation error of this solver's regularised answers by
        re-solving (:mod:`rheoflow.drivers.regularization_error`): the option
        ``solver.regularization_error`` where the solver's ``Params`` declare it, else True (a transient
        backend re-solves by marching to the steady state at eps/10, docs/transient.md)."""
        return bool(self.params.regularization_error) if "regularization_error" in type(self.params).model_fields \
            else True

    @property
    def regularization_error_method(self) -> str:
        """How the estimate is made (``auto``, ``tangent``, ``resolve``): the option
        ``solver.regularization_error_method`` where the solver's ``Params`` declare it, else auto."""
        return self.params.regularization_error_method \
            if "regularization_error_method" in type(self.params).model_fields else "auto"

    def static_growth_rate(self, problem: Problem, friction: np.ndarray) -> float | None:
        """The largest growth rate [-] of a small perturbation of the static state of ``problem`` (``u = 0``
        and the law's extra fields zero), the stress ratio being ``friction`` per cell (an array of
        ``problem.shape`` as the result holds cell fields, or flat in FiPy order), on
        this solver's discretisation: positive where the static state is unstable. None where the law
        declares no field with a static state to analyse (a local law). Drivers hand the solver to the
        scenes that need it (the incline's stopping height, :meth:`Geometry.analytic`). Default: the
        finite-volume eigenvalue problem of the declared fluidity
        (:func:`rheoflow.solvers.fluidity.static_growth_rate`, docs/physics.md section 10)."""
        from .fluidity import static_growth_rate  # scipy's eigen-solvers: not at ``rheoflow list``

        return static_growth_rate(problem, friction)

    @property
    def name(self) -> str:
        return self.registered_name or type(self).__name__


def linear_solver(name: str):
    """The registered linear solver ``name`` (``rheoflow.linear_solvers``), instantiated."""
    from ..errors import ConfigError
    from ..registry import REGISTRIES

    try:
        return REGISTRIES["linear_solver"].get(name)()
    except ConfigError as exc:
        raise ConfigError(f"solver.linear_solver: {exc}") from None
