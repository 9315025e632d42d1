"""Volume-of-fluid transport of a dense (granular) phase on the staggered in-plane grid.

The phase is its cell fraction ``c`` (``c[i, j]`` of cell ``i`` along ``x``, ``j`` along ``y``: shape
``(nx, ny)``, the cell order of :class:`~rheoflow.solvers.mac.MacGrid` and ``PlaneProblem.shape``, so that
``c.ravel()`` is a MacGrid cell vector), carried by the face velocities of that grid (``U`` on the vertical
faces, ``(nx + 1, ny)``; ``V`` on the horizontal ones, ``(nx, ny + 1)``; ``MacGrid.face_velocities``).
``dc/dt + div(c u) = 0`` is advanced one step ``dt`` by a geometric, direction-split scheme:

1. *Reconstruction* (PLIC): in each cell with ``0 < c < 1`` the interface is the line
   ``m . xi = alpha`` in the cell's unit coordinates (:mod:`rheoflow.solvers.vof_geometry`). Its normal
   ``m`` is Youngs' (the gradient of ``c`` with 1-2-1 weights on the 3 x 3 block; Youngs, in *Numerical
   Methods for Fluid Dynamics*, Academic Press 1982) or, by default, the mixed Youngs-centred one
   (``myc``: Aulisa, Manservisi, Scardovelli & Zaleski, J. Comput. Phys. 225, 2301 (2007), section 4:
   the centred-columns normal, exact for a line, unless Youngs' is further from the columns' axis); its
   constant ``alpha`` by the analytic area inversion of Scardovelli & Zaleski, J. Comput. Phys. 164, 228
   (2000).
2. *Advection*, one sweep per direction (Weymouth & Yue, J. Comput. Phys. 229, 2853 (2010), eq. 12)::

       c <- c - (F_{k+1/2} - F_{k-1/2}) + c_c (s_{k+1/2} - s_{k-1/2}),   s = u dt / dx,

   ``F`` the volume (in cell volumes) of the donor cell's strip of width ``|s|`` next to the face, cut
   from its current reconstruction (re-done before each sweep), and ``c_c = 1`` where ``c > 1/2`` at the
   step's start, 0 elsewhere, the same in both sweeps. The last term is the split's own dilation
   ``c div_x u``: the two sweeps' terms sum to ``c_c dt div u``, zero in each cell for a discretely
   solenoidal velocity, so the fluid volume changes only by what crosses the boundary, to round-off;
   and with ``|s| <= 1/2`` the fraction stays in ``[0, 1]`` to round-off in every resolved flow measured
   (their section 3; a velocity that varies on the grid scale can overshoot at that Courant number, not
   at 1/4: measured in docs/numerics.md, and reported as :attr:`VofStep.excess`). The sweep order
   alternates from step to step (:func:`sweep_order`), which makes the splitting error cancel to second
   order.

Sides (:class:`VofGrid`): ``wall`` (no flux; the normal velocity there must be zero), ``periodic`` (both
sides of an axis) and ``open`` (an outlet or inlet: the donor cell's geometric flux leaves, and what enters
carries the side's ``inflow`` fraction, 0 unless given: the light phase). For the normals a ghost layer
copies the boundary cells (an interface meets a wall or an outlet at right angles) or wraps a periodic
axis. docs/numerics.md, "Free surfaces: volume of fluid", gives the measured errors and orders.

A transient solver's step::

    grid = VofGrid.of(mac)                                   # once
    U, V = mac.face_velocities(x)
    dt = min(dt, max_step(U, V, grid.dx, grid.dy))           # Courant number 1/2
    step = advect(c, U, V, dt, grid, sweep_order(n))         # n: the number of steps taken
    # reject and retry shorter if step.excess > 1e-12; else c = step.c
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..plane_problem import SIDES, Periodic, Slip, Traction, Velocity, flows_through
from .vof_geometry import cell_segments, line_constant, strip_fraction

KINDS = ("wall", "periodic", "open")
NORMALS = ("myc", "youngs")
MAX_COURANT = 0.5  # Weymouth & Yue's bound for 0 <= c <= 1 of the split scheme


@dataclass(frozen=True)
class VofGrid:
    """The uniform grid of the fraction: ``nx x ny`` cells of ``dx x dy`` [m] from ``(x0, y0)``, one kind of
    :data:`KINDS` per side of :data:`~rheoflow.plane_problem.SIDES`, and the fraction ``inflow[side]``
    (default 0) that enters through an ``open`` side."""

    nx: int
    ny: int
    dx: float
    dy: float
    sides: Mapping[str, str]
    x0: float = 0.0
    y0: float = 0.0
    inflow: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        for side in SIDES:
            if self.sides.get(side) not in KINDS:
                raise ValueError(f"VofGrid.sides[{side!r}] = {self.sides.get(side)!r}: not one of {KINDS}")
        for axis in ("x", "y"):
            lo, hi = (self.sides[f"{axis}_{e}"] == "periodic" for e in ("min", "max"))
            if lo != hi:
                raise ValueError(f"VofGrid.sides: {axis}_min and {axis}_max must both be periodic or neither")
        for side, value in self.inflow.items():
            if self.sides.get(side) != "open" or not 0.0 <= value <= 1.0:
                raise ValueError(f"VofGrid.inflow[{side!r}] = {value!r}: an inflow fraction in [0, 1] of an open side")

    @classmethod
    def of(cls, mac, inflow: Mapping[str, float] | None = None) -> "VofGrid":
        """The grid of a :class:`~rheoflow.solvers.mac.MacGrid`, its sides' kinds read from the problem's
        conditions (:func:`side_kind`)."""
        coords = {"x_min": mac.y_centres, "x_max": mac.y_centres, "y_min": mac.x_centres, "y_max": mac.x_centres}
        sides = {s: side_kind(cond, coords[s]) for s, cond in mac.sides.items()}
        return cls(mac.nx, mac.ny, mac.dx, mac.dy, sides, mac.x0, mac.y0, dict(inflow or {}))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.nx, self.ny)

    @property
    def x_faces(self) -> np.ndarray:
        return self.x0 + self.dx * np.arange(self.nx + 1)

    @property
    def y_faces(self) -> np.ndarray:
        return self.y0 + self.dy * np.arange(self.ny + 1)

    def volume(self, c) -> float:
        """The volume of the phase per unit depth [m^2]."""
        return float(np.sum(c)) * self.dx * self.dy


def side_kind(condition, coords) -> str:
    """The VOF kind of an in-plane side condition: ``periodic``; ``wall`` for a ``Slip`` side and a ``Velocity``
    side without normal flow (at the side's face centres ``coords``); ``open`` for a ``Traction`` side (a free
    surface, an outlet) and a ``Velocity`` side with an inflow or outflow
    (:func:`~rheoflow.plane_problem.flows_through`)."""
    if isinstance(condition, Periodic):
        return "periodic"
    if isinstance(condition, Traction):
        return "open"
    if isinstance(condition, Velocity):
        return "open" if flows_through(condition, coords) else "wall"
    if isinstance(condition, Slip):
        return "wall"
    raise ValueError(f"no VOF side kind for the condition {condition!r}")


@dataclass(frozen=True)
class Plic:
    """The piecewise-linear interface of each cell: fluid where ``m1 xi + m2 eta <= alpha``; ``cut`` marks
    the cells it crosses (``0 < c < 1`` and a non-zero normal). Elsewhere the cell is full, empty, or a
    mixture without a direction (a zero normal), which fluxes its fraction uniformly."""

    m1: np.ndarray
    m2: np.ndarray
    alpha: np.ndarray
    cut: np.ndarray

    def transposed(self) -> "Plic":
        """The same interface with the axes exchanged (the sweep along ``y`` as one along ``x``)."""
        return Plic(self.m2.T, self.m1.T, self.alpha.T, self.cut.T)


def _ghost(a, periodic: bool) -> np.ndarray:
    """``a`` with one ghost row at each end of axis 0: the wrap of a periodic axis, else a copy of the end row
    (np.pad's work, without its overhead on small grids)."""
    return np.concatenate([a[-1:], a, a[:1]] if periodic else [a[:1], a, a[-1:]])


def _padded(c, grid: VofGrid) -> np.ndarray:
    """``c`` with one ghost layer: the wrap of a periodic axis, else a copy of the boundary cells (an interface
    meets a wall or an open side at right angles)."""
    p = _ghost(c, grid.sides["x_min"] == "periodic")
    return _ghost(p.T, grid.sides["y_min"] == "periodic").T


def _sums(block, centre: float):
    """The left, right, bottom and top sums of the 3 x 3 blocks (``block(di, dj)``: the neighbour at offset
    ``(di, dj)`` of each cell), weighted ``(1, centre, 1)`` along each side."""
    left = block(-1, -1) + centre * block(-1, 0) + block(-1, 1)
    right = block(1, -1) + centre * block(1, 0) + block(1, 1)
    bottom = block(-1, -1) + centre * block(0, -1) + block(1, -1)
    top = block(-1, 1) + centre * block(0, 1) + block(1, 1)
    return left, right, bottom, top


def _youngs(block):
    """Youngs' normal ``-grad c`` (unnormalised, in cell units): the 1-2-1 weighted differences. Returns
    ``(m1, m2, none)``, ``none`` where it is zero."""
    left, right, bottom, top = _sums(block, 2.0)
    m1, m2 = left - right, bottom - top
    return m1, m2, (m1 == 0) & (m2 == 0)


def _myc(block):
    """The mixed Youngs-centred normal (Aulisa et al. 2007): of the centred-columns estimates, the one whose
    columns run along the larger component (the line as ``y = f(x)`` where ``|n_x| <= |n_y|``: heights are
    column sums, the slope their centred difference); replaced by Youngs' where Youngs' lies further from
    that axis. Returns ``(m1, m2, none)``, ``none`` where neither has a direction."""
    left, right, bottom, top = _sums(block, 1.0)
    sx, sy = 0.5 * (left - right), 0.5 * (bottom - top)
    columns_y = np.abs(sx) <= np.abs(sy)
    unit = lambda s: np.where(s > 0, 1.0, -1.0)  # noqa: E731
    cx, cy = np.where(columns_y, sx, unit(sx)), np.where(columns_y, unit(sy), sy)
    yx, yy, flat = _youngs(block)
    ax, ay = np.abs(yx), np.abs(yy)
    with np.errstate(divide="ignore", invalid="ignore"):
        steeper = np.where(columns_y, ax / ay > np.abs(cx), ay / ax > np.abs(cy)) & ~flat
    none = flat & (sx == 0) & (sy == 0)
    return np.where(steeper, yx, cx), np.where(steeper, yy, cy), none


def reconstruct(c, grid: VofGrid, normals: str = "myc") -> Plic:
    """The PLIC interface of the fractions ``c`` (``normals``: ``myc`` or ``youngs``), computed in the cells
    with ``0 < c < 1`` only (their number grows like the grid's side, not its area)."""
    if normals not in NORMALS:
        raise ValueError(f"normals = {normals!r}: not one of {NORMALS}")
    c = np.asarray(c, float)
    P = _padded(c, grid)
    i, j = np.nonzero((c > 0) & (c < 1))
    near = {(di, dj): P[i + 1 + di, j + 1 + dj] for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj}
    block = lambda di, dj: near[di, dj]  # noqa: E731
    m1, m2, none = (_youngs if normals == "youngs" else _myc)(block)
    i, j, m1, m2 = i[~none], j[~none], m1[~none], m2[~none]
    cut = np.zeros(c.shape, bool)
    cut[i, j] = True
    M1, M2, alpha = np.ones(c.shape), np.zeros(c.shape), c.copy()  # full and empty cells: a vertical line
    M1[i, j], M2[i, j] = m1, m2
    alpha[i, j] = line_constant(m1, m2, c[i, j])
    return Plic(M1, M2, alpha, cut)


# -- advection -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VofStep:
    """One advection step: the new fractions ``c``; the sweep ``order`` used; ``outflow[side]`` the volume
    per unit depth [m^2] that left through each side (negative: entered); ``dilation`` the volume [m^2]
    the discrete divergence of the velocity created (``sum c_c dt div u dx dy``: zero to round-off for a
    solenoidal velocity); ``excess`` how far the new ``c`` lies outside ``[0, 1]`` (``max(-c, c - 1, 0)``:
    round-off in a resolved flow; a step controller rejects a step whose excess is not, docs/numerics.md).
    """

    c: np.ndarray
    order: str
    outflow: dict
    dilation: float
    excess: float


def sweep_order(step: int) -> str:
    """The sweep order of step number ``step`` (0, 1, ...): ``xy`` on even steps, ``yx`` on odd ones."""
    return "xy" if step % 2 == 0 else "yx"


def courant(U, V, dx: float, dy: float, dt: float) -> float:
    """The step's Courant number ``dt max(max |U| / dx, max |V| / dy)``: the split scheme's, per direction."""
    return dt * max(float(np.max(np.abs(U), initial=0.0)) / dx, float(np.max(np.abs(V), initial=0.0)) / dy)


def max_step(U, V, dx: float, dy: float, target: float = MAX_COURANT) -> float:
    """The largest ``dt`` [s] of Courant number ``target`` (infinite at rest)."""
    rate = courant(U, V, dx, dy, 1.0)
    return target / rate if rate > 0 else np.inf


def solenoidal_faces(psi, dx: float, dy: float):
    """The face velocities ``U = d psi / dy`` ``(nx + 1, ny)`` and ``V = -d psi / dx`` ``(nx, ny + 1)`` [m/s] of
    a streamfunction ``psi`` at the grid's nodes ``(nx + 1, ny + 1)`` [m^2/s]: each cell's discrete
    divergence is the sum of the four corner values with alternating signs twice over, zero to round-off
    (the inverse of ``MacGrid.streamfunction``)."""
    psi = np.asarray(psi, float)
    return np.diff(psi, axis=1) / dy, -np.diff(psi, axis=0) / dx


def _checked_courant(U, V, grid: VofGrid, dt: float):
    """The Courant numbers ``s`` of every face, after checking shapes, the wall faces (zero normal velocity,
    to 1e-12 of the largest; set to exactly zero) and the periodic ones (one velocity on both sides, to
    1e-12 of the largest; the low side's taken for both)."""
    U, V = np.array(U, float), np.array(V, float)
    if U.shape != (grid.nx + 1, grid.ny) or V.shape != (grid.nx, grid.ny + 1):
        raise ValueError(f"face velocities of shapes {U.shape}, {V.shape}; the grid takes "
                         f"{(grid.nx + 1, grid.ny)}, {(grid.nx, grid.ny + 1)}")
    scale = 1e-12 * max(np.max(np.abs(U), initial=0.0), np.max(np.abs(V), initial=0.0))
    for F, (lo, hi) in ((U, ("x_min", "x_max")), (V.T, ("y_min", "y_max"))):
        if grid.sides[lo] == "periodic":
            if np.any(np.abs(F[0] - F[-1]) > scale):
                raise ValueError(f"{lo}/{hi} are periodic but their face velocities differ "
                                 f"(by up to {np.max(np.abs(F[0] - F[-1])):.3g} m/s)")
            F[-1] = F[0]  # one face: one flux, so what leaves one side enters the other exactly
        for side, row in ((lo, 0), (hi, -1)):
            if grid.sides[side] == "wall":
                if np.any(np.abs(F[row]) > scale):
                    raise ValueError(f"{side} is a wall but its normal velocity is not zero "
                                     f"(max {np.max(np.abs(F[row])):.3g} m/s)")
                F[row] = 0.0
    return U * (dt / grid.dx), V * (dt / grid.dy)


def _face_fluxes(plic: Plic, c, s, lo: str, hi: str, inflow: tuple[float, float]) -> np.ndarray:
    """The signed volumes ``F`` (in cell volumes, positive along the axis) through the faces ``k = 0..n`` normal
    to axis 0: the fluid in the donor's strip of width ``|s|`` next to the face (the upwind cell: ``k - 1``
    for ``s > 0``, ``k`` otherwise); on the sides, nothing through a wall, the wrap of a periodic axis, the
    donor's strip leaving an open side and the inflow fraction of what enters it."""
    n = c.shape[0]
    periodic = lo == "periodic"
    upwind = lambda a: np.where(s > 0, a[:-1], a[1:])  # noqa: E731  (face k: cell k - 1 or k of a padded array)
    F = s * upwind(_ghost(c, periodic))  # a full, empty or directionless donor
    k, j = np.nonzero(upwind(_ghost(plic.cut, periodic)) & (s != 0))
    sk = s[k, j]
    d = np.where(sk > 0, k - 1, k)
    d = d % n if periodic else np.clip(d, 0, n - 1)
    width = np.abs(sk)  # a cut donor: the fluid of its strip next to the face
    start = np.where(sk > 0, 1.0 - width, 0.0)
    F[k, j] = np.sign(sk) * strip_fraction(plic.m1[d, j], plic.m2[d, j], plic.alpha[d, j], start, width, axis=0)
    for row, kind, fraction, entering in ((0, lo, inflow[0], s[0] > 0), (n, hi, inflow[1], s[n] < 0)):
        if kind == "wall":
            F[row] = 0.0
        elif kind == "open":
            F[row] = np.where(entering, s[row] * fraction, F[row])
    return F


def _sweep(c, c_c, s, axis: int, grid: VofGrid, normals: str):
    """One direction's update (Weymouth & Yue 2010, eq. 12) and the volumes [m^2] through its low and high
    sides. ``s`` are that direction's face Courant numbers."""
    plic = reconstruct(c, grid, normals)
    lo, hi = ("x_min", "x_max") if axis == 0 else ("y_min", "y_max")
    inflow = (grid.inflow.get(lo, 0.0), grid.inflow.get(hi, 0.0))
    if axis == 1:  # the y sweep is the x sweep of the transposed arrays
        c, c_c, s, plic = c.T, c_c.T, s.T, plic.transposed()
    F = _face_fluxes(plic, c, s, grid.sides[lo], grid.sides[hi], inflow)
    new = c - (F[1:] - F[:-1]) + c_c * (s[1:] - s[:-1])
    cell = grid.dx * grid.dy
    through = {lo: -float(F[0].sum()) * cell, hi: float(F[-1].sum()) * cell}
    return (new.T if axis == 1 else new), through


def advect(c, U, V, dt: float, grid: VofGrid, order: str = "xy", normals: str = "myc") -> VofStep:
    """Advance the fractions ``c`` ``(nx, ny)`` by one step ``dt`` [s] in the face velocities ``U``, ``V`` [m/s]
    (the module's scheme, sweeping in ``order``: ``xy`` or ``yx``, :func:`sweep_order`). Refuses a step of
    Courant number above 1/2 (:func:`max_step`), Weymouth & Yue's bound for ``0 <= c <= 1``; below it a
    velocity that varies on the grid scale can still overshoot, which :attr:`VofStep.excess` reports."""
    c = np.asarray(c, float)
    if c.shape != grid.shape:
        raise ValueError(f"fractions of shape {c.shape}; the grid's cells are {grid.shape} (nx, ny)")
    if order not in ("xy", "yx"):
        raise ValueError(f"order = {order!r}: 'xy' or 'yx'")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt!r}: a positive step")
    sx, sy = _checked_courant(U, V, grid, dt)
    number = max(np.max(np.abs(sx), initial=0.0), np.max(np.abs(sy), initial=0.0))
    if number > MAX_COURANT * (1 + 1e-12):
        raise ValueError(f"Courant number {number:.4g} above {MAX_COURANT}: "
                         f"take dt <= {dt * MAX_COURANT / number:.4g} s")
    c_c = (c > 0.5).astype(float)  # from the step's start, in both sweeps (Weymouth & Yue 2010)
    outflow = {}
    new = c
    for name in order:
        axis = "xy".index(name)
        new, through = _sweep(new, c_c, sx if axis == 0 else sy, axis, grid, normals)
        outflow.update(through)
    divergence = (sx[1:] - sx[:-1]) + (sy[:, 1:] - sy[:, :-1])
    excess = max(0.0, -float(new.min()), float(new.max()) - 1.0)
    return VofStep(new, order, outflow, float(np.sum(c_c * divergence)) * grid.dx * grid.dy, excess)


# -- output and mixture properties ---------------------------------------------------------------------


def interface_segments(c, grid: VofGrid, normals: str = "myc", tol: float = 1e-9) -> np.ndarray:
    """The reconstructed interface as line segments ``(k, 2, 2)`` [m] (``[[x0, y0], [x1, y1]]`` per cut
    cell, for a ``LineCollection`` or a VTK polyline), in the cells with ``tol < c < 1 - tol`` (a cell
    within ``tol`` of full or empty draws no segment). PLIC segments of neighbouring cells need not meet."""
    c = np.asarray(c, float)
    plic = reconstruct(c, grid, normals)
    ends, inside = cell_segments(plic.m1, plic.m2, plic.alpha)
    keep = plic.cut & inside & (c > tol) & (c < 1 - tol)
    i, j = np.nonzero(keep)
    xy = ends[i, j]  # (k, 2 ends, (xi, eta))
    x = grid.x0 + (i[:, None] + xy[..., 0]) * grid.dx
    y = grid.y0 + (j[:, None] + xy[..., 1]) * grid.dy
    return np.stack([x, y], axis=-1)


def face_fractions(c, grid: VofGrid):
    """The fraction on the vertical faces ``(nx + 1, ny)`` and the horizontal ones ``(nx, ny + 1)``: the mean
    of the two cells beside each face (a side's face: its one cell; a periodic side's: the wrapped pair),
    where the staggered momentum's control volumes need the mixture's density."""
    c = np.asarray(c, float)
    cx = _ghost(c, grid.sides["x_min"] == "periodic")
    cy = _ghost(c.T, grid.sides["y_min"] == "periodic").T
    return 0.5 * (cx[:-1] + cx[1:]), 0.5 * (cy[:, :-1] + cy[:, 1:])


def _volume_average(c, dense, light):
    c = np.clip(np.asarray(c, float), 0.0, 1.0)  # its round-off excursions
    return c * dense + (1.0 - c) * light


def mixture_density(c, dense, light):
    """The density of a cell's mixture [kg/m^3]: the volume average ``c rho_dense + (1 - c) rho_light``
    (``c`` clipped to ``[0, 1]``)."""
    return _volume_average(c, dense, light)
