"""The ``Geometry`` interface: a scene reduced to the problem it really needs.

Every steady scene of rheoflow reduces to one scalar elliptic equation for the along-flow velocity
``u`` on a rectangle of dimension 0, 1 or 2 (physics.md section 5):

    div( eta(|grad u|, P) grad u ) + f = 0,

with a known pressure field ``P`` (hydrostatic, or uniform), a uniform driving force ``f`` [N/m^3]
and, on each side, either a Dirichlet value (a wall) or zero flux (a free surface, a symmetry plane).
A geometry builds that :class:`Problem` from its parameters, and turns a solution into diagnostics.
It never imports FiPy: the solver builds the mesh from the axes.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Callable, ClassVar, Mapping

import numpy as np
from pydantic import BaseModel

from ..rheology.base import Rheology
from ..schema import Material

Coords = Mapping[str, np.ndarray]


@dataclass(frozen=True)
class Axis:
    """One mesh direction: its name (``"y"``, ``"z"``) and its face coordinates [m], increasing."""

    name: str
    faces: np.ndarray

    @classmethod
    def uniform(cls, name: str, length: float, cells: int) -> "Axis":
        return cls(name, np.linspace(0.0, length, cells + 1))

    @property
    def cells(self) -> int:
        return len(self.faces) - 1

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.faces[1:] + self.faces[:-1])

    @property
    def widths(self) -> np.ndarray:
        return np.diff(self.faces)


@dataclass(frozen=True)
class Boundary:
    """``dirichlet`` (u = value, a wall moving at ``value`` [m/s]) or ``neumann`` (no shear stress)."""

    kind: str
    value: float = 0.0

    @classmethod
    def wall(cls, velocity: float = 0.0) -> "Boundary":
        return cls("dirichlet", velocity)

    @classmethod
    def free(cls) -> "Boundary":
        return cls("neumann")


@dataclass(frozen=True)
class Problem:
    """A reduced steady problem. Sides are named ``<axis>_min`` / ``<axis>_max``."""

    axes: tuple[Axis, ...]
    boundaries: Mapping[str, Boundary]
    pressure: Callable[[Coords], np.ndarray]  # P [Pa] at any points given by their coordinates
    body_force: float  # f [N/m^3], along the flow
    rheology: Rheology
    material: Material
    exact: Callable[[Coords], np.ndarray] | None = None  # exact u [m/s] where one is known
    notes: dict = field(default_factory=dict)  # reduction used, symmetry, ... (written to the result)

    @property
    def dimension(self) -> int:
        return len(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.cells for a in self.axes)

    def cell_coords(self) -> dict[str, np.ndarray]:
        """Cell-centre coordinates, each of ``shape`` (indexed [i_axis0, i_axis1, ...])."""
        grids = np.meshgrid(*(a.centres for a in self.axes), indexing="ij")
        return {a.name: g for a, g in zip(self.axes, grids)}


class Geometry(ABC):
    """A scene. Subclasses set ``Params`` and implement :meth:`problem` and :meth:`diagnostics`."""

    Params: ClassVar[type[BaseModel]]
    default_cells: ClassVar[tuple[int, ...]] = (200,)

    def __init__(self, params: BaseModel, material: Material):
        self.params = params
        self.material = material

    @abstractmethod
    def problem(self, rheology: Rheology, cells: tuple[int, ...]) -> Problem:
        """The reduced problem; raises :class:`~rheoflow.errors.NoSteadyFlowError` where none exists."""

    @abstractmethod
    def diagnostics(self, problem: Problem, result) -> tuple[dict, dict]:
        """Scalar diagnostics (HDF5 attributes) and profiles (datasets) of ``/diagnostics``."""

    def solve(self, solver, rheology: Rheology, cells: tuple[int, ...]):
        """Build, solve, diagnose. Scenes that iterate over problems (an automatic depth, an inverse
        mode) override this and call ``solver.solve`` as often as they need."""
        problem = self.problem(rheology, cells)
        result = solver.solve(problem)
        result.attrs.update(problem.notes)
        result.diagnostics, result.profiles = self.diagnostics(problem, result)
        return result

    @property
    def name(self) -> str:
        return getattr(type(self), "registered_name", type(self).__name__)
