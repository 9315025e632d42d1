"""Constitutive laws. Each lives in its own module and registers under ``rheoflow.rheologies``."""
from .base import Rheology, YieldStressLaw
from .regularization import Regularization, RegularizationConfig

__all__ = ["Rheology", "YieldStressLaw", "Regularization", "RegularizationConfig"]
