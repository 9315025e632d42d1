"""The one place rheoflow imports FiPy, lazily, so that ``rheoflow list``, ``validate`` and ``--help``
never pay for it. FiPy chooses its linear-solver suite at import time from ``FIPY_SOLVERS``; unless the
user chose one, rheoflow asks for the scipy suite, which is always installed."""
from __future__ import annotations

import os
from functools import cache


@cache
def fipy():
    os.environ.setdefault("FIPY_SOLVERS", "scipy")
    import fipy as _fipy

    return _fipy


def mesh_for(axes):
    """A FiPy Grid1D or Grid2D with the cell widths of ``axes`` (x = axes[0], y = axes[1]), shifted to
    their first faces (an annulus starts at its inner radius)."""
    fp = fipy()
    if len(axes) == 1:
        mesh = fp.Grid1D(dx=axes[0].widths)
    elif len(axes) == 2:
        mesh = fp.Grid2D(dx=axes[0].widths, dy=axes[1].widths)
    else:
        raise ValueError(f"FiPy backend solves 1-D and 2-D problems, not {len(axes)}-D")
    origin = [a.faces[0] for a in axes]
    return mesh + [[o] for o in origin] if any(origin) else mesh
