"""Scenes. Each lives in its own module and registers under ``rheoflow.geometries``."""
from .base import Axis, Boundary, Geometry, Problem

__all__ = ["Axis", "Boundary", "Geometry", "Problem"]
