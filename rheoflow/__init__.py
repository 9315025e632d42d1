"""rheoflow: continuum modelling of dense granular and visco-plastic flows with pluggable rheologies.

    import rheoflow
    result = rheoflow.run("configs/inclined_plane/bagnold_glass_25deg.yaml")
    same = rheoflow.load("out.h5")

Kept light on import (the CLI's ``--help`` must be instant): the heavy modules load on first use.
"""
from __future__ import annotations


def run(config=None, overrides=None, output=None, overwrite=False):
    """Solve one run; see :func:`rheoflow.api.run`."""
    from .api import run as _run

    return _run(config, overrides, output, overwrite)


def load(path):
    """Rebuild a Result from its HDF5 file; see :func:`rheoflow.api.load`."""
    from .api import load as _load

    return _load(path)


def __getattr__(name):
    if name == "Result":
        from .result import Result

        return Result
    if name == "__version__":
        from .api import rheoflow_version

        return rheoflow_version()
    raise AttributeError(f"module 'rheoflow' has no attribute {name!r}")
