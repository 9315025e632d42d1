"""The one place rheoflow imports FiPy, lazily, so that ``rheoflow list``, ``validate`` and ``--help``
never pay for it. FiPy chooses its linear-solver suite at import time from ``FIPY_SOLVERS``; unless the
user chose one, rheoflow asks for the scipy suite, which is always installed."""
from __future__ import annotations

import os
from contextlib import contextmanager
from functools import cache

_shared = None  # {axes key: mesh} inside shared_meshes()


@cache
def fipy():
    os.environ.setdefault("FIPY_SOLVERS", "scipy")
    import fipy as _fipy

    return _fipy


@contextmanager
def shared_meshes():
    """Within it, :func:`mesh_for` builds one mesh per set of axes and returns it again (the
    discretisations of one system's fields share their mesh and FiPy's cached geometry); it is
    dropped on exit."""
    global _shared
    outer, _shared = _shared, ({} if _shared is None else _shared)
    try:
        yield
    finally:
        _shared = outer


def mesh_for(axes):
    """A FiPy Grid1D or Grid2D with the cell widths of ``axes`` (x = axes[0], y = axes[1]), shifted to
    their first faces (an annulus starts at its inner radius)."""
    if _shared is not None:
        key = tuple(id(a) for a in axes)
        if key not in _shared:
            _shared[key] = (axes, _build(axes))  # the axes kept alive, so that their ids stay theirs
        return _shared[key][1]
    return _build(axes)


def _build(axes):
    """FiPy's uniform grid where every axis is uniform (its geometry in closed form: heap 288 x 640,
    0.04 s against 0.64 s for the same cells as a non-uniform grid, equal to 1e-12), else its
    non-uniform grid of the axes' widths."""
    fp = fipy()
    if len(axes) > 2:
        raise ValueError(f"FiPy backend solves 1-D and 2-D problems, not {len(axes)}-D")
    if all(_uniform(a.widths) for a in axes):
        steps = {k: float(a.widths.mean()) for k, a in zip(("dx", "dy"), axes)}
        cells = {k: a.cells for k, a in zip(("nx", "ny"), axes)}
        mesh = (fp.Grid1D if len(axes) == 1 else fp.Grid2D)(**steps, **cells)
    elif len(axes) == 1:
        mesh = fp.Grid1D(dx=axes[0].widths)
    else:
        mesh = fp.Grid2D(dx=axes[0].widths, dy=axes[1].widths)
    origin = [a.faces[0] for a in axes]
    return mesh + [[o] for o in origin] if any(origin) else mesh


def _uniform(widths) -> bool:
    """All widths equal to round-off (an axis of ``linspace`` faces)."""
    return bool(abs(widths.max() - widths.min()) <= 1e-12 * widths.mean())
