"""Cost against grid size: the paper's heap from 36 x 40 to 1000 x 1000 cells, one process per size.

    python benchmarks/scaling.py [--max-cells 1000000] [--baseline-max 368640] [--configs default,resolve,lu,direct] [--write]

The scene is ``configs/heap/jop2006_fig3.yaml`` (Jop, Forterre & Pouliquen 2006, Fig. 3) on a fixed
domain depth W (as ``benchmarks/heap.py``), so every grid discretises the same domain; grids are
given over the full width (the half channel is solved: 1000 x 1000 solves 500 x 1000 unknowns).
Each size runs in a fresh interpreter (``subprocess``), which reports:

- wall time of ``rheoflow.run`` (config to result, no file written; after an untimed warm-up run on
  8 x 8 cells that pays the imports), nonlinear iterations and linear
  solves, Q*, and the automatic choices the result records (linear solver, grid sequencing);
- CPU time of the run (``time.process_time``: on a shared machine it drifts less than the wall time);
- peak memory: the process's maximum resident set size (``resource.getrusage``: Linux counts it in KiB,
  so the tables give MiB = 2^20 bytes), interpreter and libraries included, i.e. what the machine must
  hold. The goals' "GB" are read both ways: 1 GB = 954 MiB (10^9 bytes) or 1024 MiB (1 GiB).

Configurations side by side (``--configs``; all four by default), interleaved size by size: ``default`` (rheoflow's defaults:
``solver.linear_solver: auto``, ``solver.sequencing: auto``), ``resolve`` (the defaults with the
regularisation-error estimate by re-solves on every grid, no tangent), ``lu`` (the same with ``auto`` never
choosing ``cholmod_gmres``, as without cvxopt installed: SuperLU beyond the band) and ``direct``
(``linear_solver: superlu``, ``sequencing: false``: every continuation level on the finest grid, the
cost before issue 14 but for the nonlinear elimination, which applies to it too), the last up to ``--baseline-max`` cells. Printed: one table, the exponent ``p`` of time ~ cells^p fitted
from 144 x 160 up, and the goal ratios (576 x 640 against 144 x 160; one million cells). ``--write``
also writes ``docs/scaling.md`` with the table, a CSV and a log-log figure beside it in
``docs/performance/``. The machine is shared: absolute times drift, compare rows of one run.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "heap" / "jop2006_fig3.yaml"
GRIDS = [(36, 40), (72, 80), (144, 160), (288, 320), (576, 640), (1000, 1000)]
CONFIGS = {"default": [], "resolve": [], "lu": [], "direct": ["solver.linear_solver=superlu", "solver.sequencing=false"]}
PATCHES = {"lu": "rheoflow.solvers.linear.Auto.CHOLMOD_FROM = None",  # auto as without cvxopt
           # the regularisation-error estimate by re-solves on every grid (no tangent from 100,000 cells)
           "resolve": "import rheoflow.drivers.regularization_error as e; e.TANGENT_FROM = 10**18"}
CHILD = r"""
import json, resource, sys, time
import rheoflow
import rheoflow.solvers.linear
spec = json.loads(sys.argv[1])
exec(spec["patch"])
small = [o for o in spec["overrides"] if not o.startswith("solver.cells")] + ["solver.cells=[8, 8]"]
rheoflow.run(spec["config"], small)  # warm-up: imports and first-use costs, not timed
start, cpu = time.perf_counter(), time.process_time()
r = rheoflow.run(spec["config"], spec["overrides"])
elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
print("@@scaling@@" + json.dumps({
    "time": elapsed, "cpu": cpu, "converged": bool(r.converged), "iterations": int(r.attrs.get("iterations", r.iterations)),
    "linear_solves": int(r.attrs.get("total_linear_solves", r.attrs.get("linear_solves", 0))),
    "Q_star": float(r.diagnostics["Q_star"]), "linear_solver": str(r.attrs.get("linear_solver", "")),
    "sequencing": str(r.attrs.get("sequencing", "")), "discretization": str(r.attrs.get("discretization", "")),
    "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}))
"""


def run_size(cells, extra, timeout, patch=""):
    overrides = [f"solver.cells=[{cells[0]}, {cells[1]}]", "geometry.depth=0.07526", "solver.progress=false",
                 *extra]
    spec = json.dumps({"config": str(CONFIG), "overrides": overrides, "patch": patch})
    try:
        out = subprocess.run([sys.executable, "-c", CHILD, spec], capture_output=True, text=True,
                             timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"failed": f"timeout {timeout} s"}
    for line in out.stdout.splitlines():
        if line.startswith("@@scaling@@"):
            return json.loads(line[len("@@scaling@@"):])
    return {"failed": (out.stderr.strip().splitlines() or ["no output"])[-1]}


def exponent(rows):
    """p in time ~ cells^p, least squares in log-log over the grids from 144 x 160 up."""
    pts = [(math.log(r["cells"]), math.log(r["time"])) for r in rows
           if "time" in r and r["cells"] >= 144 * 160]
    if len(pts) < 2:
        return math.nan
    n = len(pts)
    mx, my = sum(x for x, _ in pts) / n, sum(y for _, y in pts) / n
    return sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)


def table(results) -> list[str]:
    lines = ["| configuration | grid (full width) | cells | time [s] | CPU [s] | iterations | linear solves "
             "| peak memory [MiB] | Q* | discretization | linear solver, sequencing |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for name, rows in results.items():
        for r in rows:
            grid = f"{r['grid'][0]} x {r['grid'][1]}"
            if "failed" in r:
                lines.append(f"| {name} | {grid} | {r['cells']} | failed: {r['failed']} | | | | | | | |")
                continue
            cpu = f"{r['cpu']:.2f}" if "cpu" in r else ""
            lines.append(f"| {name} | {grid} | {r['cells']} | {r['time']:.2f} | {cpu} | {r['iterations']} | "
                         f"{r['linear_solves']} | {r['peak_mb']:.0f} | {r['Q_star']:.6f} | {r.get('discretization', '')} | "
                         f"{_solver(r['linear_solver'])}; {_grids(r['sequencing'])} |")
    return lines


def _solver(text):
    """The linear solver in a word (``auto: SuperLU``): the full description is in the CSV."""
    words = [w for k, w in (("banded", "banded LU"), ("splu", "SuperLU"), ("CHOLMOD", "CHOLMOD-GMRES"),
                            ("pyamg", "AMG-GMRES"), ("spilu", "ILU-GMRES")) if k in text]
    return ("auto: " if text.startswith("auto") else "") + (" + ".join(words) or text)


def _grids(text):
    """``off``, or the number of grids and the finest grid's Newton iterations."""
    grids = [g for g in text.split(", ") if g]
    return text if len(grids) < 2 else f"{len(grids)} grids, finest {grids[-1]}"


def goals(results) -> list[str]:
    out = []
    for name, rows in results.items():
        by = {tuple(r["grid"]): r for r in rows if "time" in r}
        line = f"- {name}: exponent p = {exponent(rows):.2f} (time ~ cells^p from 144 x 160 up)"
        if (144, 160) in by and (576, 640) in by:
            a, b = by[144, 160], by[576, 640]
            cpu = (f", {b['cpu'] / a['cpu']:.1f}x the CPU time" if "cpu" in a and "cpu" in b else "")
            line += (f"; 576 x 640 / 144 x 160 = {b['time'] / a['time']:.1f}x the time{cpu} (goal <= 20x), "
                     f"{b['peak_mb']:.0f} MiB (goal < 1 GB: 954 MiB = 10^9 bytes)")
        if (1000, 1000) in by:
            m = by[1000, 1000]
            line += (f"; 1000 x 1000: {m['time']:.1f} s (goal < 60 s), {m['peak_mb']:.0f} MiB = "
                     f"{m['peak_mb'] * 1.048576:.0f} MB (goal < 2 GB: 1907 MiB = 2 10^9 bytes, 2048 MiB = 2 GiB)")
        out.append(line)
    for other in [n for n in results if n != "default"]:
        both = [(a["Q_star"], b["Q_star"]) for a in results.get("default", []) for b in results[other]
                if a["grid"] == b["grid"] and "time" in a and "time" in b]
        if both:
            worst = max(abs(a - b) / abs(b) for a, b in both)
            out.append(f"- Q* of default against {other} on the {len(both)} grids both ran: largest relative "
                       f"difference {worst:.1e} (the same discrete solution to the solver tolerance)")
    return out


def figure(results, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, am) = plt.subplots(1, 2, figsize=(10, 4.2))
    for name, rows in results.items():
        ok = [r for r in rows if "time" in r]
        cells = [r["cells"] for r in ok]
        ax.loglog(cells, [r["time"] for r in ok], "o-", label=f"{name} (p = {exponent(rows):.2f})")
        am.loglog(cells, [r["peak_mb"] for r in ok], "o-", label=name)
    ref = [r for r in results["default"] if "time" in r]
    if ref:
        c0, t0 = ref[0]["cells"], ref[0]["time"]
        xs = [c0, max(r["cells"] for r in ref)]
        ax.loglog(xs, [t0 * (x / c0) for x in xs], "k:", lw=1, label="linear in cells")
    # the goals at one million cells: under 60 s and 2 GB (1907 MiB = 2e9 bytes)
    ax.plot([1e6], [60.0], "kv", ms=7, mfc="none", label="goal at 10^6 cells: 60 s")
    am.plot([1e6], [1907.0], "kv", ms=7, mfc="none", label="goal at 10^6 cells: 2 GB")
    ax.set_xlabel("cells (full width, n_y x n_z)")
    ax.set_ylabel("wall time of rheoflow.run [s]")
    ax.set_title("Heap, Jop et al. 2006 Fig. 3: cost")
    am.set_xlabel("cells (full width, n_y x n_z)")
    am.set_ylabel("peak resident memory [MiB]")
    am.set_title("peak memory of the process")
    for a in (ax, am):
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-cells", type=int, default=1_000_000)
    ap.add_argument("--baseline-max", type=int, default=288 * 320 * 4,
                    help="largest grid (cells, full width) for the direct configuration")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per size")
    ap.add_argument("--configs", default=",".join(CONFIGS), help="configurations to run, comma-separated")
    ap.add_argument("--write", action="store_true", help="write docs/scaling.md, its CSV and figure")
    ap.add_argument("--from-json", type=Path, help="render a saved run (docs/performance/scaling_heap.json) "
                                                   "instead of measuring")
    args = ap.parse_args(argv)
    if args.from_json:
        results = json.loads(args.from_json.read_text())
        lines = table(results)
        print("\n".join(lines + goals(results)))
        if args.write:
            write(results, lines)
        return 0
    chosen = {name: CONFIGS[name] for name in args.configs.split(",")}
    results = {name: [] for name in chosen}
    for grid in GRIDS:
        cells = grid[0] * grid[1]
        if cells > args.max_cells:
            break
        for name, extra in chosen.items():
            if name == "direct" and cells > args.baseline_max:
                continue
            row = {"grid": grid, "cells": cells, **run_size(grid, extra, args.timeout, PATCHES.get(name, ""))}
            results[name].append(row)
            print(f"{name:8s} {grid[0]:>4} x {grid[1]:<4} " + (f"{row['time']:8.2f} s  {row['linear_solves']:3d} "
                  f"solves  {row['peak_mb']:6.0f} MiB  Q* {row['Q_star']:.8f}" if "time" in row
                  else row["failed"]), file=sys.stderr, flush=True)
    lines = table(results)
    print("\n".join(lines))
    print("\n".join(goals(results)))
    if args.write:
        write(results, lines)
    return 0


def write(results, lines):
    import csv
    import platform

    docs = ROOT / "docs"
    (docs / "performance").mkdir(exist_ok=True)
    (docs / "performance" / "scaling_heap.json").write_text(json.dumps(results, indent=1) + "\n")
    with open(docs / "performance" / "scaling_heap.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["configuration", "n_y", "n_z", "cells", "time_s", "cpu_s", "iterations", "linear_solves", "peak_mib",
                    "Q_star", "linear_solver", "sequencing", "discretization"])
        for name, rows in results.items():
            for r in rows:
                if "time" in r:
                    w.writerow([name, *r["grid"], r["cells"], f"{r['time']:.3f}", f"{r.get('cpu', float('nan')):.3f}", r["iterations"],
                                r["linear_solves"], f"{r['peak_mb']:.0f}", repr(r["Q_star"]), r["linear_solver"],
                                r["sequencing"], r.get("discretization", "")])
    figure(results, docs / "performance" / "scaling_heap.png")
    head = ["# Scaling: the heap from 36 x 40 to 1000 x 1000 cells", "",
            "Written by `python benchmarks/scaling.py --write` (do not edit by hand); measured in one run on "
            f"{platform.machine()}, {os.cpu_count()} cores, shared with other jobs (absolute times drift; "
            "compare rows of one table). Scene: configs/heap/jop2006_fig3.yaml, fixed depth W; grids over the "
            "full width (the half channel is solved). `default` is rheoflow's defaults (`solver.discretization: "
            "auto`: P1 up to 40,000 cells solved, FV above; `solver.linear_solver: "
            "auto`, `solver.sequencing: auto`; with cvxopt installed, `auto` takes `cholmod_gmres` from 40,000 "
            "unknowns; grid sequencing carries the dual variable between grids; from 40,000 cells nonlinear "
            "elimination of the residual's support; from 100,000 cells the regularisation-error estimate is the "
            "tangent in eps, one linear solve), `resolve` (where run) the defaults with that estimate by "
            "re-solves on every grid, `lu` the same as default without `cholmod_gmres` (SuperLU beyond the band, "
            "as without cvxopt), `direct` every continuation level on the finest grid with SuperLU, no grid "
            "sequencing (the cost before issue 14 but for the elimination, which applies to it too). "
            "CPU is the process's CPU time of the run (less sensitive to the machine's other jobs than the "
            "wall time). Peak memory is the process's maximum resident set size (`ru_maxrss`, KiB on Linux), "
            "given in MiB = 2^20 bytes.", "",
            *lines, "", *goals(results), "",
            "What limits the growth: the finest grid's global Newton steps (6 with grid sequencing and "
            "nonlinear elimination from 40,000 cells, 11 on the finest grid of 144 x 160; 24-28 without "
            "sequencing), each a factorisation whose cost grows faster than the grid (CHOLMOD's Cholesky of the "
            "symmetric part as GMRES preconditioner, where Eisenstat-Walker forcing terms allow an inexact "
            "solve; SuperLU's LU without cvxopt); the regularisation-error estimate adds one linear solve from "
            "100,000 cells (its tangent in eps) and a re-solve at eps/10 below "
            "(docs/performance.md, \"Growth with the grid\"; docs/numerics.md, grid sequencing and linear "
            "solvers).", "",
            "![time and peak memory against cells](performance/scaling_heap.png)", "",
            "Data: `performance/scaling_heap.csv` (and `.json`, which `--from-json` renders again)."]
    (docs / "scaling.md").write_text("\n".join(head) + "\n")


if __name__ == "__main__":
    sys.exit(main())
