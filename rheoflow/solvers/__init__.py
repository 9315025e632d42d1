"""Solvers. FiPy is imported only inside :mod:`rheoflow.solvers._fipy`, on first use."""
from .base import Solver

__all__ = ["Solver"]
