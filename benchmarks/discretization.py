"""Accuracy and cost of each discretisation on the heap of Jop et al. (2006) Fig. 3 (issue 20).

    OPENBLAS_NUM_THREADS=1 python benchmarks/discretization.py [--quick] [--write] [--replot]

The scene is ``configs/heap/jop2006_fig3.yaml`` with the domain depth fixed at W (``geometry.depth=0.07526``,
so that every grid discretises the same domain), rtol 1e-8, grids 18 x 20 ... 576 x 640 over the full width
(``--quick``: up to 144 x 160). Grid by grid, so that machine noise hits all alike, it solves

- for mu(I): FV regularised (the shipped eps = 1e-6 sqrt(g/d)), P1 regularised (the same eps), FV exact,
  P1 exact (``rheology.regularization.kind: none``, ``solver.continuation=null``; ``solver.discretization``
  ``fv`` or ``p1_dual``, docs/numerics.md, "Routes and options");
- for a Newtonian heap (``rheology: {model: newtonian}``, viscosity 1 Pa s) FV and P1, up to 288 x 320;
- for both laws, an **experiment**, not a config key: P1 with a node row on the free surface ("mirror"),
  by monkeypatching ``rheoflow.solvers.dual_mesh._unloaded`` to ``False`` for that run. P1 otherwise has no node
  on the free surface and drops the half-cell strip between its top nodes and the surface
  (``_node_grid`` in rheoflow/solvers/dual_mesh.py); the mirror node treats the surface like a symmetry plane.
  For mu(I) the experiment is the exact P1 solve, up to 288 x 320 (it stalls from 144 x 160 on).

Each row records the answer (Q* for mu(I), the flow rate for Newtonian), the regularisation-error estimate,
Newton iterations and linear solves (``total_iterations``, ``total_linear_solves``: the whole run, with the
regularisation-error estimate's re-solves), the wall time of ``rheoflow.run`` (``time.perf_counter``; best
of 3 up to 144 x 160, best of 1 above, after one unrecorded warm-up run of each configuration),
``converged``, and the relative error against two limits: the reference 19.013 for mu(I) (the Richardson
limit of FV regularised 144 x 160 ... 576 x 640, docs/heap.md, "Grid convergence of Q*"; for Newtonian the
Richardson limit of this run's FV finest three) and the configuration's own Richardson limit from its three
finest grids. The observed order between consecutive grids is ``log2(e_n / e_2n)`` against the reference,
and the self-convergence order of each consecutive triple ``log2((Q_1 - Q_2) / (Q_2 - Q_3))``.

``--write`` writes docs/discretization.md, docs/figures/discretization_work_precision.png and
docs/figures/discretization.csv (rows as they are measured, so a stopped run keeps its finished grids);
``--replot`` rewrites the page and the figure from that CSV without solving.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/heap.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import rheoflow  # noqa: E402
from rheoflow.solvers import dual_mesh  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "configs" / "heap" / "jop2006_fig3.yaml")
COMMAND = "OPENBLAS_NUM_THREADS=1 python benchmarks/discretization.py --write"
GRIDS = [(18, 20), (36, 40), (72, 80), (144, 160), (288, 320), (576, 640)]
QUICK_GRIDS = GRIDS[:4]
PAPER = (72, 80)
REFERENCE_Q_STAR = 19.013  # FV regularised Richardson limit of 144 x 160 ... 576 x 640: docs/heap.md
BASE = ["geometry.depth=0.07526", "solver.rtol=1e-8", "solver.progress=false"]
EXACT = ["rheology.regularization={kind: none}", "solver.continuation=null"]
P1 = ["solver.discretization=p1_dual"]
FV = ["solver.discretization=fv"]  # explicit: the default (auto) is P1 for mu(I) on uniform grids
NEWTONIAN = ["rheology={model: newtonian}"]
CSV_FIELDS = ["law", "configuration", "label", "nx", "nz", "value", "regularization_error", "iterations",
              "linear_solves", "wall_time_s", "repeats", "converged", "route", "discretization", "message"]


@dataclass(frozen=True)
class Configuration:
    """One way of solving the scene: a law, config overrides, and whether P1 gets free-surface nodes."""

    law: str  # "mu_i" or "newtonian"
    name: str  # short code name (CSV)
    label: str  # plain name (tables, legend)
    overrides: tuple[str, ...]
    mirror: bool = False  # the experiment: nodes on the free surface (monkeypatch, not a config key)
    finest: int = 576  # the largest n_y it is run on

    @property
    def quantity(self) -> str:
        return "Q_star" if self.law == "mu_i" else "flow_rate"


CONFIGURATIONS = [
    Configuration("mu_i", "fv_reg", "FV, regularised", tuple(FV)),
    Configuration("mu_i", "p1_reg", "P1, regularised", tuple(P1)),
    Configuration("mu_i", "fv_exact", "FV, exact", tuple(EXACT + FV)),
    Configuration("mu_i", "p1_exact", "P1, exact", tuple(EXACT + P1)),
    # its exact solve stalls from 144 x 160 on (docs/discretization.md): not run at 576 x 640, ~10 min for no answer
    Configuration("mu_i", "p1_exact_mirror", "P1, exact, surface nodes (experiment)", tuple(EXACT + P1), True, 288),
    Configuration("newtonian", "fv", "FV", tuple(NEWTONIAN + FV), finest=288),
    Configuration("newtonian", "p1", "P1", tuple(NEWTONIAN + P1), finest=288),
    Configuration("newtonian", "p1_mirror", "P1, surface nodes (experiment)", tuple(NEWTONIAN + P1), True, 288),
]
BEST_OF = 3  # repeats of each run up to BEST_OF_UP_TO cells across (the wall time is the best); 1 above
BEST_OF_UP_TO = 144


@contextlib.contextmanager
def surface_nodes(on: bool):
    """The experiment: with ``on``, no side counts as a free surface, so P1 keeps a node row there
    (mirrored like a symmetry plane) instead of dropping the half-cell strip beside it."""
    if not on:
        yield
        return
    saved = dual_mesh._unloaded
    dual_mesh._unloaded = lambda *args, **kwargs: False
    try:
        yield
    finally:
        dual_mesh._unloaded = saved


def solve(config: Configuration, cells, repeats=1) -> dict:
    """``config`` on ``cells`` (full width), timed around ``rheoflow.run``: the best of ``repeats`` runs."""
    overrides = [*BASE, f"solver.cells=[{cells[0]}, {cells[1]}]", *config.overrides]
    row = {"law": config.law, "configuration": config.name, "label": config.label, "nx": cells[0], "nz": cells[1],
           "repeats": repeats}
    wall = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        try:
            with surface_nodes(config.mirror):
                result = rheoflow.run(CONFIG, overrides)
        except Exception as exc:  # a refused or failed run is a row too: it says so
            return {**row, "value": math.nan, "regularization_error": math.nan, "iterations": 0, "linear_solves": 0,
                    "wall_time_s": time.perf_counter() - start, "converged": False, "route": "", "discretization": "",
                    "message": f"{type(exc).__name__}: {exc}".splitlines()[0]}
        wall = min(wall, time.perf_counter() - start)
    attrs, diag = result.attrs, result.diagnostics
    estimate = diag.get("regularization_error")
    return {**row, "value": float(diag[config.quantity]),
            "regularization_error": math.nan if estimate is None else float(estimate),
            "iterations": int(attrs.get("total_iterations", 0)),
            "linear_solves": int(attrs.get("total_linear_solves", 0)),
            "wall_time_s": wall, "converged": bool(result.converged),
            "route": str(attrs.get("exact_method", attrs.get("strategy", ""))),
            "discretization": str(attrs.get("discretization", "")), "message": str(attrs.get("message", ""))}


def measure(grids, configurations=CONFIGURATIONS, on_row=None, best_of=BEST_OF) -> list[dict]:
    """Every configuration on every grid up to its ``finest``, interleaved grid by grid, the wall time the best
    of ``best_of`` runs up to ``BEST_OF_UP_TO`` cells across,
    after one unrecorded warm-up run of each on the coarsest grid (the first call of a process pays for lazy
    imports and caches: 0.69 s instead of 0.05 s at 18 x 20)."""
    for config in configurations:
        solve(config, grids[0])
    rows = []
    for cells in grids:
        for config in configurations:
            if cells[0] > config.finest:
                continue
            row = solve(config, cells, best_of if cells[0] <= BEST_OF_UP_TO else 1)
            rows.append(row)
            print(f"{cells[0]:>4} x {cells[1]:<4} {config.law:>9} {config.label:<40} {row['value']:.6g} "
                  f"converged {row['converged']} {row['wall_time_s']:.2f} s {row['iterations']} it", flush=True)
            if on_row:
                on_row(rows)
    return rows


def richardson(values):
    """``(order, limit)`` of three values on grids refined by 2 (NaN if they do not converge monotonically)."""
    q1, q2, q3 = values
    d1, d2 = q1 - q2, q2 - q3
    if not d1 * d2 > 0:
        return math.nan, math.nan
    p = math.log2(d1 / d2)
    return p, q3 - d2 / (2**p - 1)


def _order(e_coarse, e_fine):
    return math.log2(e_coarse / e_fine) if e_coarse > 0 and e_fine > 0 else math.nan


def summarise(rows) -> dict:
    """Per configuration (``(law, name)``): its rows by grid with errors and orders, its Richardson limit and
    the reference limit. The Newtonian reference is FV's own Richardson limit (there is no published one)."""
    series = {}
    for row in rows:
        series.setdefault((row["law"], row["configuration"]), []).append(row)
    out = {}
    for key, mine in series.items():
        mine.sort(key=lambda r: r["nx"])
        q = [r["value"] for r in mine]
        finest_three = q[-3:] if len(q) >= 3 else [math.nan] * 3
        order, limit = richardson(finest_three)
        out[key] = {"rows": mine, "richardson_order": order, "richardson_limit": limit,
                    "triple_orders": [richardson(q[k:k + 3])[0] for k in range(len(q) - 2)]}
    newtonian_fv = out.get(("newtonian", "fv"), {}).get("richardson_limit", math.nan)
    for (law, _), s in out.items():
        s["reference"] = REFERENCE_Q_STAR if law == "mu_i" else newtonian_fv
        errors = [abs(r["value"] / s["reference"] - 1) for r in s["rows"]]
        own = [abs(r["value"] / s["richardson_limit"] - 1) for r in s["rows"]]
        s["errors"], s["errors_own"] = errors, own
        s["orders"] = [math.nan] + [_order(a, b) for a, b in zip(errors, errors[1:])]
    return out


# ---------------------------------------------------------------- output: CSV, figure, page

def write_csv(rows, path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, CSV_FIELDS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row[k] for k in CSV_FIELDS})


def read_csv(path: Path) -> list[dict]:
    rows = []
    with path.open() as f:
        for row in csv.DictReader(f):
            for k in ("nx", "nz", "iterations", "linear_solves"):
                row[k] = int(row[k])
            row["repeats"] = int(row.get("repeats") or 1)
            for k in ("value", "regularization_error", "wall_time_s"):
                row[k] = float(row[k]) if row[k] != "" else math.nan
            row["converged"] = row["converged"] == "True"
            rows.append(row)
    return rows


STYLES = {"fv_reg": ("C0", "o", "-"), "p1_reg": ("C1", "s", "-"), "fv_exact": ("C2", "^", "--"),
          "p1_exact": ("C3", "D", "--"), "p1_exact_mirror": ("C4", "v", ":"),
          "fv": ("C0", "o", "-"), "p1": ("C1", "s", "-"), "p1_mirror": ("C4", "v", ":")}


def _plot_configuration(ax, name, s):
    """One configuration's line, its markers (open where the run did not converge) and grid labels."""
    points = [(r["wall_time_s"], e, r) for r, e in zip(s["rows"], s["errors"]) if e > 0]
    if not points:
        return
    color, marker, line = STYLES.get(name, ("k", "x", "-"))
    # keep neighbours' labels apart: the experiment's above left, exact and Newtonian FV below, the rest above
    offset, align = ((-6, 6), "right") if name.endswith("mirror") else (
        ((5, -10) if "exact" in name or name == "fv" else (5, 4)), "left")
    ax.loglog([p[0] for p in points], [p[1] for p in points], color=color, ls=line, label=s["rows"][0]["label"])
    for t, e, r in points:
        ax.plot(t, e, marker=marker, color=color, mfc=color if r["converged"] else "white", ls="")
        ax.annotate(f"{r['nx']}x{r['nz']}", (t, e), textcoords="offset points", xytext=offset, fontsize=7,
                    color=color, ha=align)


def plot(summary, path: Path):
    """Work-precision: wall time against |Q/Q_limit - 1|, one line per configuration, one panel per law."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = [("mu_i", "mu(I) heap: error of Q* against 19.013"),
            ("newtonian", "Newtonian heap: error of the flow rate against FV's Richardson limit")]
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 5.4), constrained_layout=True)
    for ax, (law, title) in zip(axes, laws):
        for (lw, name), s in summary.items():
            if lw == law:
                _plot_configuration(ax, name, s)
        ax.set_xlabel("wall time of the run [s]")
        ax.set_ylabel("relative error |Q/Q_limit - 1| [-]")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="major", alpha=0.3)
        ax.margins(0.08)  # room for the grid labels at the ends
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="lower left", title="open marker: not converged", title_fontsize=7)
    fig.suptitle("Heap of Jop et al. (2006) Fig. 3, depth W: accuracy against cost of each discretisation",
                 fontsize=12)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _fmt(x, spec):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def table(summary, law) -> str:
    """The rows of ``law``: one line per configuration and grid."""
    name = "Q*" if law == "mu_i" else "flow rate [m^2/s]"
    head = (f"| configuration | grid | {name} | error vs limit | order | error vs own limit | reg. error est. "
            "| Newton its | linear solves | time [s] | converged |\n" + "|---" * 11 + "|\n")
    lines = []
    for (lw, _), s in summary.items():
        if lw != law:
            continue
        for k, r in enumerate(s["rows"]):
            value = _fmt(r["value"], ".5f" if law == "mu_i" else ".6g")
            lines.append(f"| {r['label']} | {r['nx']} x {r['nz']} | {value} "
                         f"| {_fmt(100 * s['errors'][k], '.3f')} % | {_fmt(s['orders'][k], '.2f')} "
                         f"| {_fmt(100 * s['errors_own'][k], '.3f')} % | {_fmt(r['regularization_error'], '.1e')} "
                         f"| {r['iterations']} | {r['linear_solves']} | {_fmt(r['wall_time_s'], '.2f')} "
                         f"| {'yes' if r['converged'] else 'no: ' + r['message']} |")
    return head + "\n".join(lines) + "\n"


def limits_table(summary) -> str:
    head = ("| law | configuration | Richardson limit (three finest) | order (three finest) | self-convergence "
            "orders (consecutive triples) |\n|---|---|---|---|---|\n")
    lines = [f"| {law} | {s['rows'][0]['label']} | {_fmt(s['richardson_limit'], '.5g')} "
             f"| {_fmt(s['richardson_order'], '.2f')} | {', '.join(_fmt(o, '.2f') for o in s['triple_orders'])} |"
             for (law, _), s in summary.items()]
    return head + "\n".join(lines) + "\n"


def paper_grid_errors(summary) -> dict:
    """``{name: error}`` of each mu(I) configuration at the paper's grid (72 x 80)."""
    out = {}
    for (law, name), s in summary.items():
        for r, e in zip(s["rows"], s["errors"]):
            if law == "mu_i" and (r["nx"], r["nz"]) == PAPER:
                out[name] = e
    return out


READING = "## Reading"


def kept_reading(path: Path) -> str:
    """The hand-written reading of an existing page (from its "## Reading" heading on): it interprets the
    numbers, so a rerun keeps it and its author checks it against the new tables."""
    text = path.read_text() if path.exists() else ""
    return text[text.index(READING):] if READING in text else f"{READING}\n\n(to be written from the tables)\n"


def page(summary, grids, reading="") -> str:
    machine = f"{platform.machine()}, {os.cpu_count()} cores shared with other jobs, OpenBLAS one thread"
    finest = grids[-1]
    return f"""# Accuracy and cost of the discretisations on the heap

Measured by `{COMMAND}` (one run;
{machine}). Grids {grids[0][0]} x {grids[0][1]} ... {finest[0]} x {finest[1]} over the full width
(the half channel solved), interleaved grid by grid; a time is one `rheoflow.run`, with the
regularisation-error estimate where there is one, best of 3 up to 144 x 160 and best of 1 above, after an
unrecorded warm-up run of each configuration.
The scene is the paper's heap (`configs/heap/jop2006_fig3.yaml`, `--set geometry.depth=0.07526`: depth W,
theta = 22.6 deg, `solver.rtol` 1e-8). **FV** is `solver.discretization: fv` (cell-centred finite volumes),
**P1** `p1_dual` (P1 elements on the dual triangulation of the cell centres, docs/numerics.md, "Routes and
options"); **regularised** is the shipped Bercovier-Engelman eps = 1e-6 sqrt(g/d) with its continuation,
**exact** `--set rheology.regularization='{{kind: none}}' --set solver.continuation=null`. The rows marked
**experiment** are P1 with a node row on the free surface, made by monkeypatching
`rheoflow.solvers.dual_mesh._unloaded` to return `False` (there is no config key for it).

The mu(I) limit 19.013 is the Richardson limit of FV regularised on 144 x 160, 288 x 320, 576 x 640
(docs/heap.md, "Grid convergence of Q*"); each configuration's own Richardson limit from its three finest
grids is given too. The Newtonian heap (`rheology: {{model: newtonian}}`, 1 Pa s) has no published limit: its
reference is the Richardson limit of this run's FV 72 x 80 ... 288 x 320. "order" is `log2(e_n / e_2n)` of
the error against the limit between a grid and the next coarser one. The CSV is
[figures/discretization.csv](figures/discretization.csv).

![work-precision](figures/discretization_work_precision.png)

## mu(I) heap: Q*

{table(summary, "mu_i")}
## Newtonian heap: flow rate

{table(summary, "newtonian")}
## Limits and self-convergence orders

{limits_table(summary)}
{reading}"""


def write_outputs(rows, grids, docs: Path = ROOT / "docs"):
    summary = summarise(rows)
    write_csv(rows, docs / "figures" / "discretization.csv")
    plot(summary, docs / "figures" / "discretization_work_precision.png")
    target = docs / "discretization.md"
    target.write_text(page(summary, grids, kept_reading(target)))
    return summary


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="grids up to 144 x 160")
    ap.add_argument("--write", action="store_true", help="write docs/discretization.md, its figure and CSV")
    ap.add_argument("--replot", action="store_true", help="rewrite the page and figure from the CSV, no solving")
    args = ap.parse_args(argv)
    grids = QUICK_GRIDS if args.quick else GRIDS
    docs = ROOT / "docs"
    if args.replot:
        rows = read_csv(docs / "figures" / "discretization.csv")
        grids = sorted({(r["nx"], r["nz"]) for r in rows})
    else:
        save = (lambda rows: write_csv(rows, docs / "figures" / "discretization.csv")) if args.write else None
        rows = measure(grids, on_row=save)
    summary = write_outputs(rows, grids, docs) if args.write or args.replot else summarise(rows)
    print(limits_table(summary))
    for name, e in paper_grid_errors(summary).items():
        print(f"paper grid 72 x 80, {name}: {100 * e:.3f} % from {REFERENCE_Q_STAR}")


if __name__ == "__main__":
    main()
