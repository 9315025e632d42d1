"""The volume-of-fluid transport (rheoflow/solvers/vof.py, vof_geometry.py; docs/numerics.md, "Free surfaces:
volume of fluid"): the PLIC cell geometry against closed forms, exact translation of straight interfaces,
the observed orders of benchmarks/vof_advection.py on its two coarsest grids, conservation to round-off,
the bounds, the sides' bookkeeping and the refusals."""
from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from rheoflow.config import load_config
from rheoflow.solvers import vof
from rheoflow.solvers.vof import VofGrid, advect, solenoidal_faces, sweep_order
from rheoflow.solvers.vof_geometry import (area_fraction, cell_segments, disc_fraction, line_constant,
                                           rectangle_fraction, strip_fraction)

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("bench_vof_advection", ROOT / "benchmarks" / "vof_advection.py")
bench = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # dataclasses look the module up
spec.loader.exec_module(bench)

SIDES = ("x_min", "x_max", "y_min", "y_max")


def grid(nx, ny, kind="periodic", h=None, **sides):
    h = h or 1.0 / ny
    return VofGrid(nx, ny, h, h, {s: sides.get(s, kind) for s in SIDES})


# -- cell geometry ------------------------------------------------------------------------------------


@pytest.mark.parametrize("m1, m2, alpha, area", [
    (1.0, 0.0, 0.3, 0.3),  # a vertical line
    (1.0, 1.0, 0.5, 0.125),  # the corner triangle
    (-1.0, -1.0, -1.5, 0.125),  # the opposite corner's
    (2.0, 1.0, 1.0, 0.25),  # the triangle (0, 0), (1/2, 0), (0, 1)
    (1.0, 3.0, 2.0, 0.5),  # through the centre
    (0.5, -2.0, -3.0, 0.0), (0.5, -2.0, 3.0, 1.0),  # beyond the cell
])
def test_the_area_fraction_is_the_closed_form_one(m1, m2, alpha, area):
    assert area_fraction(m1, m2, alpha) == pytest.approx(area, abs=1e-15)


def test_the_line_constant_inverts_the_area_for_any_normal():
    rng = np.random.default_rng(0)
    m1, m2, c = rng.standard_normal(2000), rng.standard_normal(2000), rng.random(2000)
    m1[:50], m2[50:100] = 0.0, 0.0  # lines along the cell's sides
    c[:10], c[10:20] = 0.0, 1.0
    assert np.max(np.abs(area_fraction(m1, m2, line_constant(m1, m2, c)) - c)) < 1e-14


def test_strips_add_up_to_the_cell_and_match_a_sampled_one():
    rng = np.random.default_rng(1)
    m1, m2, c, a = rng.standard_normal(500), rng.standard_normal(500), rng.random(500), rng.random(500)
    alpha = line_constant(m1, m2, c)
    for axis in (0, 1):
        whole = strip_fraction(m1, m2, alpha, 0.0, a, axis) + strip_fraction(m1, m2, alpha, a, 1.0 - a, axis)
        assert np.max(np.abs(whole - c)) < 1e-14
    xi = (np.arange(1000) + 0.5) / 1000
    X, Y = np.meshgrid(xi, xi, indexing="ij")
    alpha = line_constant(0.3, -0.8, 0.4)
    sampled = np.mean((0.3 * X - 0.8 * Y <= alpha) & (X >= 0.7))
    assert strip_fraction(0.3, -0.8, alpha, 0.7, 0.3, 0) == pytest.approx(sampled, abs=2e-3)


def test_a_segment_lies_on_its_line_and_ends_on_the_cell_edges():
    rng = np.random.default_rng(2)
    m1, m2, c = rng.standard_normal(300), rng.standard_normal(300), 0.01 + 0.98 * rng.random(300)
    alpha = line_constant(m1, m2, c)
    ends, inside = cell_segments(m1, m2, alpha)
    assert inside.all()
    assert np.max(np.abs(m1[:, None] * ends[..., 0] + m2[:, None] * ends[..., 1] - alpha[:, None])) < 1e-14
    on_edge = np.min(np.minimum(np.abs(ends), np.abs(ends - 1)), axis=-1)  # one coordinate is 0 or 1
    assert np.max(on_edge) < 1e-14 and ends.min() > -1e-14 and ends.max() < 1 + 1e-14
    (a, b), = cell_segments(1.0, 1.0, 0.5)[0][None]
    assert np.hypot(*(a - b)) == pytest.approx(math.sqrt(0.5), abs=1e-15)


def test_the_disc_and_rectangle_fractions_are_exact():
    xf, yf = np.linspace(0, 1, 41), np.linspace(0, 0.75, 21)  # non-square cells
    c = disc_fraction(xf, yf, (0.43, 0.37), 0.23)
    assert c.sum() * (xf[1] - xf[0]) * (yf[1] - yf[0]) == pytest.approx(math.pi * 0.23**2, rel=1e-14)
    i, j = np.argwhere((c > 0.2) & (c < 0.8))[0]
    s = (np.arange(1000) + 0.5) / 1000
    X, Y = np.meshgrid(xf[i] + s * (xf[i + 1] - xf[i]), yf[j] + s * (yf[j + 1] - yf[j]), indexing="ij")
    assert c[i, j] == pytest.approx(np.mean((X - 0.43) ** 2 + (Y - 0.37) ** 2 <= 0.23**2), abs=3e-4)
    box = rectangle_fraction(xf, yf, (0.11, 0.52, 0.2, 0.9))
    assert box.sum() * (xf[1] - xf[0]) * (yf[1] - yf[0]) == pytest.approx(0.41 * 0.55, rel=1e-13)


# -- transport ----------------------------------------------------------------------------------------


def band(g, slope, low, high):
    """The exact fractions of the periodic band ``low < y - slope x < high`` (modulo 1 in y)."""
    x0, y0 = g.x_faces[:-1, None], g.y_faces[None, :-1]
    below = lambda b: area_fraction(-slope * g.dx, g.dy, slope * x0 + b - y0)  # noqa: E731
    return sum(below(high + k) - below(low + k) for k in range(-4, 5))


@pytest.mark.parametrize("slope, normals", [(0.0, "youngs"), (0.0, "myc"), (1 / 3, "myc"), (1.0, "myc"), (2.0, "myc")])
def test_a_straight_band_is_translated_exactly(slope, normals):
    """The centred columns reconstruct a line exactly (3 x 3 block), and each sweep of a uniform velocity moves
    it exactly: the band is the exact translated one at every step, to round-off (Youngs' normal only for a
    grid-aligned band)."""
    ny = 16
    g = grid(round(ny / slope) if 0 < slope < 1 else ny, ny)  # one period of the band along x
    u, v = 0.8, 0.3
    c = band(g, slope, 0.0, 0.5)
    U, V = np.full((g.nx + 1, ny), u), np.full((g.nx, ny + 1), v)
    dt = 0.5 * g.dx / u
    for k in range(24):
        c = advect(c, U, V, dt, g, sweep_order(k), normals).c
    shift = 24 * dt * (v - slope * u)
    assert np.max(np.abs(c - band(g, slope, shift, 0.5 + shift))) < 1e-14


def test_youngs_normal_does_not_translate_an_inclined_band_exactly():
    g = grid(48, 16)
    c = band(g, 1 / 3, 0.0, 0.5)
    U, V = np.full((49, 16), 0.8), np.zeros((48, 17))
    for k in range(8):
        c = advect(c, U, V, 0.5 / 16 / 0.8, g, sweep_order(k), "youngs").c
    assert np.max(np.abs(c - band(g, 1 / 3, -8 * 0.5 / 16 / 3, 0.5 - 8 * 0.5 / 16 / 3))) > 1e-4


@pytest.fixture(scope="module")
def rows():
    cases = ("translation", "rotation", "vortex2")
    return bench.with_orders([bench.run(bench.CASES[name], n) for name in cases for n in (32, 64)])


@pytest.mark.parametrize("case", ["translation", "rotation", "vortex2"])
def test_the_shape_error_is_second_order_for_a_smooth_shape(rows, case):
    """L1 error after the period against the exact initial fractions, 32^2 -> 64^2 (measured 1.87, 2.01,
    2.13; the table of docs/numerics.md to 256^2)."""
    fine = next(r for r in rows if r["case"] == case and r["n"] == 64)
    assert 1.8 < fine["order"] < 2.6, fine


@pytest.mark.parametrize("case", ["translation", "rotation", "vortex2"])
def test_volume_is_conserved_to_round_off_and_the_fraction_stays_bounded(rows, case):
    for r in (r for r in rows if r["case"] == case):
        assert abs(r["mass"]) < 1e-13, r
        assert r["min"] > -1e-12 and r["over"] < 1e-12, r
        assert abs(r["dilation"]) < 1e-14, r


def white_noise_flow(n, seed, target):
    """A periodic solenoidal velocity of a white-noise streamfunction (the worst case: it varies on the grid
    scale), a random 0/1 field, and the step of Courant number ``target``."""
    rng = np.random.default_rng(seed)
    psi = np.pad(rng.standard_normal((n, n)), ((0, 1), (0, 1)), mode="wrap")
    U, V = solenoidal_faces(psi, 1.0 / n, 1.0 / n)
    return U, V, (rng.random((n, n)) > 0.5).astype(float), vof.max_step(U, V, 1.0 / n, 1.0 / n, target)


def test_a_grid_scale_velocity_keeps_the_bounds_at_courant_one_quarter_and_reports_its_excess_at_one_half():
    n, g = 24, grid(24, 24)
    U, V, c, dt = white_noise_flow(n, 0, 0.25)
    v0 = g.volume(c)
    for k in range(100):
        step = advect(c, U, V, dt, g, sweep_order(k))
        c = step.c
        assert -1e-12 < c.min() and c.max() < 1 + 1e-12 and step.excess < 1e-12
    assert g.volume(c) == pytest.approx(v0, rel=1e-13)
    excesses = []
    for seed in range(4):
        U, V, c, dt = white_noise_flow(n, seed, 0.5)
        for k in range(50):
            step = advect(c, U, V, dt, g, sweep_order(k))
            c = step.c
            assert step.excess == pytest.approx(max(0.0, -c.min(), c.max() - 1.0), abs=0)
            excesses.append(step.excess)
    assert max(excesses) > 1e-3  # the bound of the split scheme needs a resolved velocity at Courant 1/2


def test_the_volume_change_is_the_outflow_and_the_dilation():
    """Through open sides and with a velocity that is not solenoidal: the volume's change is exactly what the
    step reports (the boundary fluxes, and ``c_c dt div u`` of each cell)."""
    n = 32
    g = grid(n, n, "open")
    rng = np.random.default_rng(5)
    U, V = 0.5 + 0.2 * rng.random((n + 1, n)), 0.3 * rng.standard_normal((n, n + 1))
    c = disc_fraction(g.x_faces, g.y_faces, (0.8, 0.5), 0.3)
    dt = vof.max_step(U, V, g.dx, g.dy, 0.4)
    for k in range(20):
        step = advect(c, U, V, dt, g, sweep_order(k))
        change = g.volume(step.c) - g.volume(c)
        assert change == pytest.approx(step.dilation - sum(step.outflow.values()), abs=1e-15)
        c = step.c
    assert step.outflow["x_max"] > 0 and step.dilation != 0


def test_an_open_side_lets_the_phase_out_and_its_inflow_fraction_in():
    n = 16
    sides = {"x_min": "open", "x_max": "open", "y_min": "periodic", "y_max": "periodic"}
    U, V = np.full((n + 1, n), 1.0), np.zeros((n, n + 1))
    dt = 0.5 / n
    leaving = VofGrid(n, n, 1 / n, 1 / n, sides)
    c = rectangle_fraction(leaving.x_faces, leaving.y_faces, (0.5, 1.0, 0.0, 1.0))
    out = 0.0
    for k in range(3 * n):  # the slab leaves through x_max, and nothing comes back
        step = advect(c, U, V, dt, leaving, sweep_order(k))
        c, out = step.c, out + step.outflow["x_max"]
    assert out == pytest.approx(0.5, abs=1e-14) and np.max(np.abs(c)) < 1e-15
    filling = VofGrid(n, n, 1 / n, 1 / n, sides, inflow={"x_min": 1.0})
    c = np.zeros((n, n))
    for k in range(n):  # a front enters at unit speed: half the box after t = 1/2
        c = advect(c, U, V, dt, filling, sweep_order(k)).c
    assert np.allclose(c, rectangle_fraction(filling.x_faces, filling.y_faces, (0.0, 0.5, 0.0, 1.0)), atol=1e-15)


def test_a_wall_carries_no_flux():
    n = 16
    g = grid(n, n, "wall")
    psi = np.outer(np.sin(np.pi * np.linspace(0, 1, n + 1)), np.sin(np.pi * np.linspace(0, 1, n + 1))) ** 2
    U, V = solenoidal_faces(psi, 1 / n, 1 / n)
    c = rectangle_fraction(g.x_faces, g.y_faces, (0.0, 1.0, 0.0, 0.4))  # a layer along the bottom wall
    step = advect(c, U, V, vof.max_step(U, V, 1 / n, 1 / n), g)
    assert all(v == 0.0 for v in step.outflow.values())
    assert g.volume(step.c) == pytest.approx(0.4, rel=1e-14)


# -- interface, mixture, sides, refusals ------------------------------------------------------------------


def test_the_interface_segments_lie_on_the_circle():
    n, r = 64, 0.2
    g = grid(n, n)
    c = disc_fraction(g.x_faces, g.y_faces, (0.5, 0.5), r)
    seg = vof.interface_segments(c, g)
    radius = np.hypot(seg[..., 0] - 0.5, seg[..., 1] - 0.5)
    assert np.max(np.abs(radius - r)) < 0.05 * g.dx
    length = np.hypot(*(seg[:, 1] - seg[:, 0]).T).sum()
    assert length == pytest.approx(2 * math.pi * r, rel=2e-3)


def test_mixture_rules():
    c = np.array([0.0, 0.5, 1.0])
    assert np.allclose(vof.mixture_density(c, 1500.0, 1.0), [1.0, 750.5, 1500.0])


def test_face_fractions_average_the_cells_beside_each_face():
    c = np.arange(12.0).reshape(4, 3) / 12
    cu, cv = vof.face_fractions(c, grid(4, 3, "wall", y_min="periodic", y_max="periodic"))
    assert cu.shape == (5, 3) and cv.shape == (4, 4)
    assert np.allclose(cu[1:-1], 0.5 * (c[1:] + c[:-1])) and np.allclose(cu[[0, -1]], c[[0, -1]])
    assert np.allclose(cv[:, 1:-1], 0.5 * (c[:, 1:] + c[:, :-1]))
    assert np.allclose(cv[:, 0], 0.5 * (c[:, 0] + c[:, -1])) and np.allclose(cv[:, -1], cv[:, 0])


def test_the_sides_and_face_velocities_of_an_in_plane_problem():
    """The kinds read from the in-plane problem's sides, and the staggered grid's own face arrays taken as
    they are (any unknowns: the walls' faces hold zero, the periodic ones one value, the volume's change is
    what the step reports)."""
    from rheoflow.solvers.stokes import StokesSystem

    kinds = {}
    for kind in ("cavity", "periodic_chute"):
        cfg = load_config(None, ["rheology.model=newtonian", f"geometry.kind={kind}", "solver.cells=[6,5]"])
        problem = cfg.geometry.cls(cfg.geometry.params, cfg.material).problem(cfg.build_rheology(), (6, 5))
        mac = StokesSystem(problem).grid
        g = VofGrid.of(mac)
        kinds[kind] = g.sides
        assert (g.nx, g.ny, g.dx, g.dy) == (6, 5, mac.dx, mac.dy)
        U, V = mac.face_velocities(np.random.default_rng(7).standard_normal(mac.size))
        c = rectangle_fraction(g.x_faces, g.y_faces, (g.x0, g.x0 + 6 * g.dx, g.y0, g.y0 + 3.5 * g.dy))
        step = advect(c, U, V, vof.max_step(U, V, g.dx, g.dy), g)
        assert g.volume(step.c) - g.volume(c) == pytest.approx(step.dilation - sum(step.outflow.values()),
                                                               abs=1e-14 * g.volume(c))
    assert set(kinds["cavity"].values()) == {"wall"}  # a lid slides along its wall
    assert kinds["periodic_chute"] == {"x_min": "periodic", "x_max": "periodic", "y_min": "wall", "y_max": "open"}


def test_bad_input_is_refused():
    g = grid(8, 4, "wall")
    c, U, V = np.zeros((8, 4)), np.zeros((9, 4)), np.zeros((8, 5))
    with pytest.raises(ValueError, match=r"fractions of shape \(4, 8\)"):
        advect(c.T, U, V, 0.1, g)
    U[-1, 2] = 1.0
    with pytest.raises(ValueError, match="x_max is a wall but its normal velocity is not zero"):
        advect(c, U, V, 0.1, g)
    U[-1, 2], U[3, 1] = 0.0, 1.0
    with pytest.raises(ValueError, match="Courant number 0.8 above 0.5"):
        advect(c, U, V, 0.2, g)
    with pytest.raises(ValueError, match="order = 'yy'"):
        advect(c, U, V, 0.01, g, order="yy")
    with pytest.raises(ValueError, match="normals = 'elvira'"):
        vof.reconstruct(c, g, "elvira")
    with pytest.raises(ValueError, match="x_min and x_max must both be periodic"):
        VofGrid(4, 4, 1.0, 1.0, {"x_min": "periodic", "x_max": "wall", "y_min": "wall", "y_max": "wall"})
    with pytest.raises(ValueError, match=r"inflow\['y_min'\]"):
        VofGrid(4, 4, 1.0, 1.0, {s: "wall" for s in SIDES}, inflow={"y_min": 1.0})
