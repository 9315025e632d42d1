"""The ``Solver`` interface: ``solve(problem) -> Result``.

A solver has a pydantic ``Params`` model (validated from the ``solver`` config section) and turns a
:class:`~rheoflow.geometry.base.Problem` into a :class:`~rheoflow.result.Result` carrying the cell
fields of the core contract and its convergence record. Register it under ``rheoflow.solvers``.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Annotated, ClassVar

import numpy as np
from pydantic import AfterValidator, BaseModel, Field

from ..geometry.base import Problem
from ..result import Result


def _positive_cells(v):
    for n in [v] if isinstance(v, int) else (v or []):
        if n < 1:
            raise ValueError("cell counts must be positive" + ("" if isinstance(v, int) else f", got {v}"))
    return v


CellsField = Field(None, description="cells per axis (a number for 1-D, a list [n_y, n_z] for 2-D); "
                                    "the scene's default if omitted")
Cells = Annotated[int | list[int] | None, AfterValidator(_positive_cells)]
"""The ``cells`` parameter of a mesh-based solver: ``cells: Cells = CellsField``."""


class Solver(ABC):
    Params: ClassVar[type[BaseModel]]

    def __init__(self, params: BaseModel):
        self.params = params

    @abstractmethod
    def solve(self, problem: Problem, initial: np.ndarray | None = None) -> Result:
        """Solve ``problem``; ``initial`` is a starting velocity of shape ``problem.shape``."""

    @property
    def name(self) -> str:
        return getattr(type(self), "registered_name", type(self).__name__)


def cell_fields(problem: Problem, u: np.ndarray, shear_rate: np.ndarray, pressure: np.ndarray) -> dict:
    """The core contract's cell fields from the velocity, the cell shear rate and the pressure.

    ``yielded`` uses the stress criterion ``|tau| > tau_y(P)`` (physics.md section 4), never a
    strain-rate threshold; ``friction`` is ``|tau|/P`` and ``inertial_number`` ``|gd| d/sqrt(P/rho_s)``."""
    law, m = problem.rheology, problem.material
    eta = law.viscosity(shear_rate, pressure)
    tau = eta * shear_rate
    with np.errstate(divide="ignore", invalid="ignore"):
        friction = np.where(pressure > 0, tau / pressure, np.nan)
        inertial = np.where(pressure > 0, shear_rate * m.d / np.sqrt(pressure / m.rho_s), np.nan)
    yield_stress = law.yield_stress(pressure)
    yielded = (tau > yield_stress) if np.any(yield_stress > 0) else shear_rate > 0
    fields = {"u": u, "pressure": pressure, "shear_rate": shear_rate, "inertial_number": inertial,
              "friction": friction, "viscosity": eta, "shear_stress": tau, "yielded": yielded.astype(np.int8)}
    ill_posed = law.ill_posed(inertial)  # None for laws that are not mu(I)-type
    if ill_posed is not None:
        fields["ill_posed"] = np.asarray(ill_posed).astype(np.int8)
    return fields
