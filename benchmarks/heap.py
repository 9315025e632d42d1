"""The heap of Jop et al. (2006) Fig. 3: Newton against Picard and against one FiPy linear solve,
grid convergence, and the cost of 4 x the paper's resolution, measured side by side in one run.

    python benchmarks/heap.py [--repeat 3] [--no-picard] [--no-4x]

The scene is ``configs/heap/jop2006_fig3.yaml`` (W = 142 d, theta = 22.6 deg, half channel, fixed
domain depth W so that every grid discretises the same domain). Printed:

1. one table: grid (full-width equivalent, n_y x n_z), strategy, nonlinear iterations, linear
   solves, wall time (best of ``--repeat``, ``rheoflow.run`` end to end), Q*, and its difference from
   the finest grid; the observed order of Q* and V~ from the three finest grids;
2. at the paper's resolution: Picard / Newton wall-time ratio (both to the same relative residual
   1e-8 on the same grid and the same continuation), and Newton / (one FiPy linear solve of that
   grid: DiffusionTerm with a face viscosity, LinearLUSolver, as one Picard sweep does);
3. 4 x the paper's resolution in each direction, run in a fresh interpreter: wall time and peak
   memory (maximum resident set size), and the exponent of wall time against the number of cells.

Absolute times drift on a shared machine; the ratios are the result.
"""
from __future__ import annotations

import os

# SuperLU calls small BLAS kernels; a multi-threaded OpenBLAS on a loaded 2-core machine makes them
# several times slower (measured: 144x160 Newton 4.8 s threaded, 1.7 s single-threaded). Every
# strategy below runs under the same setting, so the ratios compare like with like.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402  (after the thread settings, which must precede numpy)
import json  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import rheoflow  # noqa: E402

CONFIG = str(Path(__file__).resolve().parents[1] / "configs" / "heap" / "jop2006_fig3.yaml")
PAPER = (72, 80)  # half-channel equivalent of the paper's 71 x 80
GRIDS = [(36, 40), (72, 80), (144, 160)]
FOUR_X = (288, 320)
TOL = 1e-8


def overrides(cells, strategy="newton"):
    return [f"solver.cells=[{cells[0]}, {cells[1]}]", f"solver.strategy={strategy}", f"solver.rtol={TOL}",
            "geometry.depth=0.07526"]


def best_run(cells, strategy, repeat):
    best = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = rheoflow.run(CONFIG, overrides(cells, strategy))
        elapsed = time.perf_counter() - start
        if best is None or elapsed < best[0]:
            best = (elapsed, result)
    return best


def fipy_linear_solve_time(cells, repeat=10):
    """One linear solve of the grid the way one Picard sweep does it (FiPy terms and LU solver)."""
    from rheoflow.config import load_config
    from rheoflow.solvers import _fipy
    from rheoflow.solvers.operators import Discretization

    cfg = load_config(CONFIG, overrides(cells))
    law = cfg.build_rheology()
    geometry = cfg.geometry.cls(cfg.geometry.params, cfg.material)
    disc = Discretization.build(geometry.problem(law, cells))
    fp = _fipy.fipy()
    var = fp.CellVariable(mesh=disc.mesh, value=0.0)
    var.constrain(fp.FaceVariable(mesh=disc.mesh, value=disc.wall_value),
                  where=fp.FaceVariable(mesh=disc.mesh, value=disc.dirichlet))
    coeff = fp.FaceVariable(mesh=disc.mesh, value=1.0)
    equation = fp.DiffusionTerm(coeff=coeff) + fp.CellVariable(mesh=disc.mesh, value=disc.force / disc.volumes)
    solver = fp.LinearLUSolver(tolerance=1e-15, iterations=10)
    u = np.zeros(len(disc.volumes))
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        coeff.setValue(disc.face_viscosity(u, law))
        equation.solve(var, solver=solver)
        times.append(time.perf_counter() - start)
        u = np.array(var.value)
    return min(times)


def fresh_interpreter_run(cells):
    """Wall time and peak RSS of one Newton solve in a new process (so the peak is its own)."""
    code = (
        "import json, resource, time, rheoflow\n"
        f"rheoflow.run({CONFIG!r}, {overrides((8, 8))!r})\n"
        "t = time.perf_counter()\n"
        f"r = rheoflow.run({CONFIG!r}, {overrides(cells)!r})\n"
        "t = time.perf_counter() - t\n"
        "print(json.dumps({'time': t, 'rss_kb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,\n"
        "  'Q_star': r.diagnostics['Q_star'], 'iterations': r.iterations, 'converged': r.converged,\n"
        "  'linear_solves': r.attrs['total_linear_solves']}))\n")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-picard", action="store_true", help="skip Picard (minutes on the paper's grid)")
    parser.add_argument("--no-4x", action="store_true", help="skip 4 x the paper's resolution")
    args = parser.parse_args()
    rheoflow.run(CONFIG, overrides((8, 8)))  # import FiPy once, outside the timings

    rows = []
    for cells in GRIDS:
        elapsed, r = best_run(cells, "newton", args.repeat)
        rows.append((cells, "newton", r, elapsed))
    if not args.no_picard:
        elapsed, r = best_run(PAPER, "picard", 1)
        rows.append((PAPER, "picard", r, elapsed))
    four = None
    if not args.no_4x:
        four = fresh_interpreter_run(FOUR_X)
    finest = four["Q_star"] if four else rows[len(GRIDS) - 1][2].diagnostics["Q_star"]

    print(f"{'grid':>9} {'strategy':>8} {'iter':>6} {'solves':>7} {'time [s]':>9} {'Q*':>10} {'Q* - finest':>12}")
    for cells, strategy, r, elapsed in rows:
        q = r.diagnostics["Q_star"]
        flag = "" if r.converged else "  (not converged)"
        print(f"{cells[0]:>4}x{cells[1]:<4} {strategy:>8} {r.iterations:>6} {r.attrs['total_linear_solves']:>7} "
              f"{elapsed:>9.3f} {q:>10.5f} {q - finest:>12.2e}{flag}")
    if four:
        print(f"{FOUR_X[0]:>4}x{FOUR_X[1]:<4} {'newton':>8} {four['iterations']:>6} {four['linear_solves']:>7} "
              f"{four['time']:>9.3f} {four['Q_star']:>10.5f} {0.0:>12.2e}")

    newton = {cells: (r, t) for cells, s, r, t in rows if s == "newton"}
    qs = [newton[c][0].diagnostics["Q_star"] for c in GRIDS] + ([four["Q_star"]] if four else [])
    vs = [newton[c][0].diagnostics["V_tilde"] for c in GRIDS]
    if len(qs) >= 3:
        q = qs[-3:]
        print(f"observed order of Q* (grids {len(qs) - 2}..{len(qs)}): "
              f"{math.log2(abs(q[0] - q[1]) / abs(q[1] - q[2])):.2f}")
    print(f"observed order of V~ (Newton grids): {math.log2(abs(vs[0] - vs[1]) / abs(vs[1] - vs[2])):.2f}")

    t_newton = newton[PAPER][1]
    t_linear = fipy_linear_solve_time(PAPER)
    print(f"\npaper resolution {PAPER[0]}x{PAPER[1]} (solved on the half channel {PAPER[0] // 2}x{PAPER[1]}):")
    print(f"  Newton                    {t_newton:8.3f} s")
    print(f"  one FiPy linear solve     {t_linear:8.4f} s   Newton / linear solve = {t_newton / t_linear:6.1f}")
    if not args.no_picard:
        picard = next((r, t) for c, s, r, t in rows if s == "picard")
        print(f"  Picard                    {picard[1]:8.3f} s   Picard / Newton      = {picard[1] / t_newton:6.1f}"
              f"   ({picard[0].iterations} sweeps, converged {picard[0].converged})")
    if four:
        n_cells = [c[0] // 2 * c[1] for c in GRIDS] + [FOUR_X[0] // 2 * FOUR_X[1]]
        times = [newton[c][1] for c in GRIDS] + [four["time"]]
        slope = np.polyfit(np.log(n_cells), np.log(times), 1)[0]
        print(f"\n4 x resolution {FOUR_X[0]}x{FOUR_X[1]} ({n_cells[-1]} cells solved): {four['time']:.2f} s, "
              f"peak memory {four['rss_kb'] / 1024:.0f} MB, converged {four['converged']}")
        print(f"  wall time grows like (cells)^{slope:.2f} over {n_cells[0]}..{n_cells[-1]} cells")


if __name__ == "__main__":
    main()
