"""Comparative studies: a base config swept over config keys, run locally or on Dask, tabulated.

    from rheoflow.study import load_study, run_study
    out = run_study(load_study("configs/studies/rheology_comparison.yaml"), "out/")

See docs/studies.md for the study file and the output folder (``cases/*.h5``, ``summary.csv``, PNGs).
Light on import (the CLI's parser imports :mod:`rheoflow.study.cli`): the engine loads on first use.
"""
from __future__ import annotations

_EXPORTS = {"Study": "runner", "load_study": "runner", "run_study": "runner", "Case": "sweep",
            "config_hash": "sweep"}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        from importlib import import_module

        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'rheoflow.study' has no attribute {name!r}")
