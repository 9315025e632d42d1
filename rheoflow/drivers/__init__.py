"""Drivers: the outer loops that answer a scene by calling a solver (or none).

A geometry says which driver answers it (:meth:`Geometry.driver`); :func:`rheoflow.run` runs it. A
driver builds problems from the geometry, calls :meth:`Solver.solve` as often as it needs, and
finishes the result through the geometry's own definitions (:func:`finish`): observables, the full
domain, diagnostics. It reads only what a solver returns (the :class:`~rheoflow.result.Result`),
never a solver's internals.

- :class:`SingleSolve`: one problem, one solve (the default);
- :class:`Analytic`: an exact answer that needs no mesh solve (recorded as ``solver = "analytic"``);
- :class:`AutoDepth`: the depth of the domain grown until a static zone separates flow and base;
- :class:`InverseSlope`: the slope that carries an imposed flow rate.
"""
from .analytic import Analytic, AnalyticAnswer
from .base import Driver, SingleSolve, Tally, finish
from .depth import AutoDepth
from .inverse import InverseSlope

__all__ = ["Analytic", "AnalyticAnswer", "AutoDepth", "Driver", "InverseSlope", "SingleSolve", "Tally", "finish"]
