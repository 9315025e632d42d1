"""Work-precision of the exact yield-stress solve against regularised Newton, side by side in one run.

    python benchmarks/exact.py [--repeat 3] [--out docs/performance] [--heap]

Scenes (200 cells): the Bingham film with a plug (tau_y = 20 Pa, physics.md 5a) and the mu(I) incline at
20.91 deg, 0.01 deg above yield (physics.md section 8). For each: the exact solve
(``regularization.kind: none``) and Bercovier-Engelman regularised Newton at eps = 1e-2 ... 1e-10 sqrt(g/d),
wall time (best of ``--repeat``) against the relative L2 error to the closed-form profile (which includes
the grid's own error, the floor every curve reaches). Writes ``exact_<scene>.csv`` and ``.png`` (error vs
time, both axes log) under ``--out``. ``--heap`` adds the paper's heap (72 x 80): the error of Q* of
each solve against the grid-converged Q* = 19.02 (the exact solve on the dual-mesh P1 problem, regularised
Newton on the FV one), and the h_max/W grid study of the exact solve (18 x 20 ... 144 x 160).
``--cylindrical`` adds the cylindrical scenes (docs/cylindrical.md): the annular cell (mu(I) config, 200
cells; Bingham tau_i = 2 tau_y) against its quadrature, and the split-bottom config (112 x 48), exact
against the shipped regularised config, band centre and width side by side, with a grid study of both
(``exact_cylindrical.csv``; ``docs/figures/split_bottom_exact.png``: surface profiles and the exact solve's
zones). Absolute times drift on a shared machine; compare within one run.
"""
from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

import rheoflow
from timing import best_run

G, H = 9.81, 0.01
F = 0.6 * 2500.0 * G * math.sin(math.radians(25.0))
MU_S, MU_2, I0, D = math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279, 0.53e-3
EPS = (1e-2, 1e-4, 1e-6, 1e-8, 1e-10)


def film(z, tau_y=20.0):
    h0 = H - tau_y / F
    zc = np.minimum(z, h0)
    return F / 2 * (2 * h0 * zc - zc**2)


def bagnold(z, theta=20.91):
    t = math.tan(math.radians(theta))
    i = I0 * (t - MU_S) / (MU_2 - t)
    return 2 / 3 * (i / D) * math.sqrt(0.6 * G * math.cos(math.radians(theta))) * (H**1.5 - (H - z) ** 1.5)


SCENES = {
    "bingham_film": ({"rheology": {"model": "bingham", "yield_stress": 20.0},
                      "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": H}}, film),
    "incline_near_yield": ({"geometry": {"theta_deg": 20.91, "depth": H}}, bagnold),
}


def config(base, cells, kind, eps=1e-6):
    out = {k: dict(v) for k, v in base.items()}
    out.setdefault("rheology", {})["regularization"] = {"kind": kind, "scale": eps}
    out["solver"] = {"cells": cells, "rtol": 1e-10}
    return out


def measure(name, repeat, cells=200):
    base, exact = SCENES[name]
    rows = []
    for kind, eps in [("none", 1.0)] + [("bercovier_engelman", e) for e in EPS]:
        t, r = best_run(config(base, cells, kind, eps), repeat)
        ue = exact(r.mesh["z"])
        rows.append({"method": "exact" if kind == "none" else f"regularised eps={eps:g}", "eps": eps if kind != "none" else 0.0,
                     "time_s": t, "linear_solves": r.attrs["linear_solves"], "converged": r.converged,
                     "l2_error": float(np.linalg.norm(r.u - ue) / np.linalg.norm(ue))})
    return rows


OFFSETS = [(6, 4), (6, -11), (-6, 4), (-6, -11), (6, 14), (-6, -21), (6, -21), (-6, 14)]
"""Candidate label positions around a point [points]; negative x puts the label to the point's left."""


def _label_points(fig, ax, labels, markers):
    """Annotate each (text, x, y) at the first offset whose box overlaps neither an earlier label nor any
    marker: the eps points of a work-precision curve often sit within a label's width of each other."""
    ax.margins(x=0.3, y=0.3)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    dots = [ax.transData.transform((x, y)) for x, y in markers]
    taken = []
    for text, x, y in labels:
        for dx, dy in OFFSETS:
            a = ax.annotate(text, (x, y), textcoords="offset points", xytext=(dx, dy), fontsize=7,
                            ha="left" if dx > 0 else "right")
            box = a.get_window_extent(renderer).expanded(1.05, 1.15)
            hit = any(box.overlaps(b) for b in taken) or any(box.padded(4).contains(px, py) for px, py in dots)
            if not hit or (dx, dy) == OFFSETS[-1]:
                taken.append(box)
                break
            a.remove()


def figure(name, rows, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    reg = [r for r in rows if r["eps"] > 0]
    ax.loglog([r["time_s"] for r in reg], [r["l2_error"] for r in reg], "o-", label="regularised Newton (eps in sqrt(g/d))")
    ex = [r for r in rows if r["eps"] == 0]
    ax.loglog([r["time_s"] for r in ex], [r["l2_error"] for r in ex], "s", color="C3", ms=8, label="exact (kind: none)")
    _label_points(fig, ax, [(f"eps={r['eps']:g}", r["time_s"], r["l2_error"]) for r in reg],
                  [(r["time_s"], r["l2_error"]) for r in rows])
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("relative error of Q* vs grid-converged [-]" if name == "heap" else
                  "relative L2 error of u vs closed form [-]")
    ax.set_title({"bingham_film": "Bingham film with plug, 200 cells",
                  "incline_near_yield": "mu(I) incline at 20.91 deg, 200 cells",
                  "heap": "heap (Jop et al. Fig. 3), 72 x 80; Q* vs grid-converged 19.02"}[name], fontsize=10)
    from matplotlib.ticker import FormatStrFormatter, LogLocator, MaxNLocator, NullFormatter

    times = [r["time_s"] for r in rows]
    # a readable time axis: 1-2-5 ticks over a wide span, four plain ones within a narrow one
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)) if max(times) > 5 * min(times)
                               else MaxNLocator(nbins=4))
    ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.xaxis.set_minor_formatter(NullFormatter())  # log-axis minor labels collide
    ax.legend(fontsize=8)
    ax.margins(x=0.3, y=0.3)
    fig.tight_layout()
    fig.savefig(out / f"exact_{name}.png", dpi=120)
    plt.close(fig)


Q_REFERENCE = 19.02
"""Grid-converged Q* of the heap (docs/heap.md, "Grid convergence of Q*": Richardson limit of two FV grid
families to 576 x 640, 19.02 +- 0.01): the errors below are against it, so they include each scheme's
discretisation error (P1 on the dual mesh for the exact solve, FV for regularised Newton)."""


EXACT_P1 = ["rheology.regularization.kind=none", "solver.continuation=null", "solver.discretization=p1_dual"]
"""The exact solve on the dual-mesh P1 problem (the 2-D scenes; the shipped configs' continuation removed)."""


def heap_rows(repeat, cells=(72, 80)):
    """The paper's heap: Q* and h_max/W of the exact solve and of regularised Newton at each eps, their
    error against the grid-converged Q* and their wall times."""
    path = Path(__file__).resolve().parents[1] / "configs" / "heap" / "jop2006_fig3.yaml"
    load = rheoflow.config.load_config
    grid = f"solver.cells=[{cells[0]}, {cells[1]}]"
    t_ex, ex = best_run(load(path, [*EXACT_P1, grid]), repeat)
    rows = [{"method": "exact", "eps": 0.0, "time_s": t_ex, "linear_solves": ex.attrs["linear_solves"],
             "converged": ex.converged, "Q_star": ex.diagnostics["Q_star"], "h_over_W": ex.diagnostics["h_over_W"],
             "l2_error": abs(ex.diagnostics["Q_star"] / Q_REFERENCE - 1)}]
    for eps in EPS:
        sets = [f"rheology.regularization.scale={eps}", grid, "solver.rtol=1e-10",
                "solver.continuation=[1e-1, 1e-3, 1e-5, 1e-7, 1e-9]"]
        t, r = best_run(load(path, sets), repeat)
        rows.append({"method": f"regularised eps={eps:g}", "eps": eps, "time_s": t,
                     "linear_solves": r.attrs["linear_solves"], "converged": r.converged,
                     "Q_star": r.diagnostics["Q_star"], "h_over_W": r.diagnostics["h_over_W"],
                     "l2_error": abs(r.diagnostics["Q_star"] / Q_REFERENCE - 1)})
    shipped = load(path, [grid])  # the shipped regularised config, the cost reference
    t, r = best_run(shipped, repeat)
    rows.append({"method": "regularised (shipped)", "eps": float("nan"),  # eps 1e-6, not in the figure
                 "time_s": t, "linear_solves": r.attrs["linear_solves"],
                 "converged": r.converged, "Q_star": r.diagnostics["Q_star"], "h_over_W": r.diagnostics["h_over_W"],
                 "l2_error": abs(r.diagnostics["Q_star"] / Q_REFERENCE - 1)})
    return rows


def heap_study(grids=((18, 20), (36, 40), (72, 80), (144, 160))):
    """h_max/W (strain-rate support) and Q* of the exact solve under grid refinement, beside the
    regularised (shipped config) values on the same grids."""
    path = Path(__file__).resolve().parents[1] / "configs" / "heap" / "jop2006_fig3.yaml"
    load = rheoflow.config.load_config
    print(f"{'grid':>10} {'exact h/W':>10} {'exact Q*':>10} {'t exact':>8} {'reg h/W':>8} {'reg Q*':>9} {'t reg':>7}")
    for cells in grids:
        grid = f"solver.cells=[{cells[0]}, {cells[1]}]"
        t_ex, ex = best_run(load(path, [*EXACT_P1, grid, "solver.max_iterations=1000"]), 1)
        t_re, re = best_run(load(path, [grid]), 1)
        print(f"{cells[0]:>4} x {cells[1]:<3} {ex.diagnostics['h_over_W']:10.4f} {ex.diagnostics['Q_star']:10.4f} "
              f"{t_ex:8.2f} {re.diagnostics['h_over_W']:8.4f} {re.diagnostics['Q_star']:9.4f} {t_re:7.2f}  "
              f"({ex.attrs['exact_method']}, {ex.attrs['multiplier_updates']} updates, {ex.iterations} Newton)")


CONFIGS = Path(__file__).resolve().parents[1] / "configs"
ANNULI = {"annulus mu(I) couette, 200 cells": (CONFIGS / "annular_shear" / "mu_i_couette.yaml", []),
          "annulus Bingham tau_i = 2 tau_y, 200 cells": (
              CONFIGS / "annular_shear" / "mu_i_couette.yaml",
              ["rheology.model=bingham", "rheology.yield_stress=10", "rheology.plastic_viscosity=1",
               "geometry.inner_shear_stress=20"])}


def cylindrical_rows(repeat, split_cells=(112, 48)):
    """The cylindrical scenes: exact against the shipped regularised config, same run. Annulus: relative
    L2 error against the quadrature; split bottom: band centre and width (no exact reference)."""
    from rheoflow.config import load_config as load
    rows = []
    for name, (path, sets) in ANNULI.items():
        for method, extra in (("exact", ["rheology.regularization.kind=none"]), ("regularised (shipped)", [])):
            t, r = best_run(load(path, [*sets, *extra]), repeat)
            rows.append({"scene": name, "method": method, "time_s": t, "linear_solves": r.attrs["linear_solves"],
                         "converged": r.converged, "l2_error": r.diagnostics["l2_error"],
                         "band_centre": float("nan"), "band_width": float("nan")})
    grid = f"solver.cells=[{split_cells[0]}, {split_cells[1]}]"
    for method, extra in (("exact", EXACT_P1), ("regularised (shipped)", [])):
        t, r = best_run(load(CONFIGS / "split_bottom" / "mu_i_fenistein.yaml", [grid, *extra]), repeat)
        rows.append({"scene": f"split bottom {split_cells[0]} x {split_cells[1]}", "method": method, "time_s": t,
                     "linear_solves": r.attrs["linear_solves"], "converged": r.converged, "l2_error": float("nan"),
                     "band_centre": r.diagnostics["band_centre"], "band_width": r.diagnostics["band_width"]})
    return rows


def split_bottom_study(grids=((28, 12), (56, 24), (112, 48), (224, 96))):
    """Band centre and width of the exact solve under grid refinement, beside the shipped regularised ones."""
    from rheoflow.config import load_config as load
    path = CONFIGS / "split_bottom" / "mu_i_fenistein.yaml"
    print(f"{'grid':>10} {'exact R_c':>10} {'W':>8} {'t':>6} {'reg R_c':>9} {'W':>8} {'t':>6}  [mm, s]")
    for cells in grids:
        grid = f"solver.cells=[{cells[0]}, {cells[1]}]"
        t_ex, ex = best_run(load(path, [*EXACT_P1, grid]), 1)
        t_re, re = best_run(load(path, [grid]), 1)
        print(f"{cells[0]:>4} x {cells[1]:<3} {1e3 * ex.diagnostics['band_centre']:10.3f} "
              f"{1e3 * ex.diagnostics['band_width']:8.3f} {t_ex:6.2f} {1e3 * re.diagnostics['band_centre']:9.3f} "
              f"{1e3 * re.diagnostics['band_width']:8.3f} {t_re:6.2f}  ({ex.attrs['exact_method']}, "
              f"{ex.iterations} Newton, {ex.attrs['multiplier_updates']} updates; reg {re.attrs['linear_solves']} solves)")


def split_bottom_figure(path, cells=(112, 48)):
    """``docs/figures/split_bottom_exact.png``: the surface omega/Omega of the exact and the regularised
    solve, and the exact solve's zones in (r, z): turning rigidly with the disc, at rest, sheared."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    from rheoflow.config import load_config as load
    config = CONFIGS / "split_bottom" / "mu_i_fenistein.yaml"
    grid = f"solver.cells=[{cells[0]}, {cells[1]}]"
    ex = rheoflow.run(load(config, [*EXACT_P1, grid]))
    reg = rheoflow.run(load(config, [grid]))
    r, z = 1e3 * ex.mesh["r"], 1e3 * ex.mesh["z"]
    omega = ex.config["geometry"]["disc_angular_velocity"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(6.4, 5.6), gridspec_kw={"height_ratios": [1, 1.1]})
    for res, style, label in ((reg, "-", "regularised (eps 1e-6 sqrt(g/d))"), (ex, "--", "exact (kind: none)")):
        a.plot(r, res.u[:, -1] / ex.mesh["r"] / omega, style, label=label)
    a.axvline(1e3 * ex.config["geometry"]["disc_radius"], color="0.6", lw=0.8, label="disc edge R_s")
    a.set_xlim(70, 110)
    a.set_xlabel("r [mm]")
    a.set_ylabel("surface omega / Omega [-]")
    a.set_title(f"split bottom, H = 30 mm, {cells[0]} x {cells[1]}: surface angular velocity", fontsize=10)
    a.legend(fontsize=8)
    w = ex.u / ex.mesh["r"][:, None] / omega
    zone = np.where(ex.fields["yielded"].astype(bool), 1, np.where(w == 0.0, 0, 2))
    cmap = ListedColormap(["#d9d9d9", "#d62728", "#1f77b4"])
    b.pcolormesh(r, z, zone.T, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
    b.set_xlabel("r [mm]")
    b.set_ylabel("z [mm]")
    b.set_title("exact solve: at rest (grey), sheared (red), turning with the disc (blue)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "performance")
    parser.add_argument("--heap", action="store_true")
    parser.add_argument("--cylindrical", action="store_true", help="only the cylindrical scenes")
    parser.add_argument("--replot", action="store_true", help="redraw the figures from the CSVs under --out, run nothing")
    args = parser.parse_args()
    if args.replot:
        for path in sorted(args.out.glob("exact_*.csv")):
            if path.stem == "exact_cylindrical":  # a table, no figure
                continue
            with open(path, newline="") as fh:
                rows = [{k: (v if k == "method" else float(v) if k not in ("converged",) else v == "True")
                         for k, v in row.items()} for row in csv.DictReader(fh)]
            figure(path.stem.removeprefix("exact_"), rows, args.out)
        return
    rheoflow.run(None, ["solver.cells=10"])  # import FiPy once, outside the timings
    args.out.mkdir(parents=True, exist_ok=True)
    if args.cylindrical:
        rows = cylindrical_rows(args.repeat)
        with open(args.out / "exact_cylindrical.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        for r in rows:
            print(f"{r['scene']:>44} {r['method']:>22} {r['time_s']:8.4f} s {r['linear_solves']:4d} solves  "
                  f"L2 {r['l2_error']:.2e}  R_c {r['band_centre']:.5f} m  W {r['band_width']:.5f} m  "
                  f"converged {r['converged']}")
        split_bottom_study()
        split_bottom_figure(Path(__file__).resolve().parents[1] / "docs" / "figures" / "split_bottom_exact.png")
        return
    tables = {name: measure(name, args.repeat) for name in SCENES}
    if args.heap:
        tables["heap"] = heap_rows(args.repeat)
        heap_study()
    for name, rows in tables.items():
        with open(args.out / f"exact_{name}.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        figure(name, rows, args.out)
        exact_t = rows[0]["time_s"]
        for r in rows:
            extra = f"  Q* {r['Q_star']:.6f}  h/W {r['h_over_W']:.4f}" if "Q_star" in r else ""
            print(f"{name:>20} {r['method']:>24} {r['time_s']:8.4f} s (x{r['time_s'] / exact_t:4.2f} exact) "
                  f"{r['linear_solves']:4d} solves  error {r['l2_error']:.2e}  converged {r['converged']}{extra}")


if __name__ == "__main__":
    main()
