"""The robustness matrix of issue 20: every case converges or is refused with its documented exit code,
answers do not depend on the tolerance, and the exact answer is the eps -> 0 limit of the regularised one.

    python benchmarks/robustness.py [--quick] [--write] [--csv PATH] [--only FAMILY[,FAMILY]] [--timeout S]

The whole product of the axes (heap slope x grid x rtol x depth x law x route x discretisation) is about
2,500 heap runs; the matrix below is designed instead so that every value of every axis is run and the
risky combinations are crossed (docs/robustness.md lists the families):

- ``heap``: the paper's heap (configs/heap/jop2006_fig3.yaml) at depth W on its grid 72 x 80, slope x rtol x
  route (regularised at the file's eps = 1e-6 / exact, ``kind: none``) x discretisation for mu(I), and for
  Bingham, Drucker-Prager, Herschel-Bulkley (plugin) at a few slopes; NGF (regularised, FV: its own field
  has no exact route nor P1 problem) at every slope.
- ``heap_grid``: 36 x 40 ... 288 x 320, route x discretisation x slopes x rtol 1e-8 / 1e-12.
- ``heap_auto``: the automatic depth, route x discretisation x slopes.
- ``heap_limit``: exact against eps = 1e-9 regularised (continuation 1e-2 ... 1e-8 down to it), both at
  rtol 1e-10, per slope, law and discretisation.
- ``incline``, ``annulus``, ``split_bottom`` (the shipped configs) with their laws and both routes, and
  ``ngf_split``: the NGF split-bottom cell at the shipped grid 112 x 48 and 2x finer both ways.
- ``refused``: combinations the options tree refuses (exit 2) and slopes with no steady flow (exit 3).

Each case is run in-process as ``rheoflow run`` runs it (rheoflow.cli._run without the file): a config
error, a physics without steady flow or a failed solve raise the :mod:`rheoflow.errors` class of their exit
code, an unconverged result is exit 4, anything else is exit 1 (a bug); a case still running after
``--timeout`` seconds is recorded as exit 1 with "timeout" (never reached on the full matrix, see
docs/robustness.md). Three checks (:func:`checks`):

1. outcome: each case ends in its expected exit code (0, or 2 / 3 where it says why);
2. tolerance: the answers of one case (same overrides but rtol) at rtol <= 1e-8 agree to relative 1e-5;
3. limit: exact and eps = 1e-9 regularised answers on one discretisation agree to relative 1e-5, or to the
   regularised run's own ``regularization_error`` estimate where that is larger (a heap near yield, whose
   creep is a larger part of the flow); both static (exact Q* = 0, regularised all creep) also agrees.

``--write`` writes docs/robustness.md (the matrix, counts per outcome, every failure with its overrides
and message, the worst disagreements, the command and the date) and docs/robustness.csv.
``--quick`` runs a subset of a few minutes (tests/test_robustness.py runs smaller pieces of it).
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the other benchmarks: single-threaded BLAS
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from datetime import datetime, timezone  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {
    "heap": ROOT / "configs" / "heap" / "jop2006_fig3.yaml",
    "incline": ROOT / "configs" / "inclined_plane" / "bagnold_glass_25deg.yaml",
    "annulus": ROOT / "configs" / "annular_shear" / "mu_i_couette.yaml",
    "split_bottom": ROOT / "configs" / "split_bottom" / "mu_i_fenistein.yaml",
}
DEPTH_W = "geometry.depth=0.07526"  # the heap's depth W = 142 d
SLOPES = (20.95, 21.0, 22.0, 22.6, 23.5, 26.0, 30.0, 32.5)
RTOLS = (1e-6, 1e-8, 1e-10, 1e-12)
GRIDS = ((36, 40), (72, 80), (144, 160), (288, 320))
YIELD_LAWS = ("mu_i", "bingham", "drucker_prager", "herschel_bulkley")
LAWS = YIELD_LAWS + ("nonlocal_fluidity",)
DISCRETIZATIONS = ("fv", "p1_dual")
TOL_RTOL = 1e-5    # check 2: agreement across rtol <= 1e-8
TOL_LIMIT = 1e-5   # check 3: exact against eps = 1e-9
LIMIT_EPS = 1e-9
LIMIT_CONTINUATION = "solver.continuation=[1.0e-2, 1.0e-4, 1.0e-6, 1.0e-8]"
OBSERVABLES = {"heap": ("Q_star",), "incline": ("Q_star",), "split_bottom": ("band_width", "band_centre")}


# -- cases -----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """One run: a shipped config and its ``--set`` overrides, what it is expected to end in, and why."""

    family: str
    config: str                     # a key of CONFIGS
    sets: tuple[str, ...]
    observables: tuple[str, ...]
    law: str = "mu_i"
    route: str = "regularised"      # "regularised", "exact" or "limit" (regularised at eps = 1e-9)
    expect: int = 0
    why: str = ""                   # the reason of an expected exit code other than 0
    labels: dict = field(default_factory=dict, compare=False, hash=False)

    @property
    def rtol(self) -> float | None:
        values = [float(s.split("=", 1)[1]) for s in self.sets if s.startswith("solver.rtol=")]
        return values[-1] if values else None

    def group(self) -> tuple:
        """The case without its tolerance: the runs of check 2."""
        return (self.family, self.config) + tuple(s for s in self.sets if not s.startswith("solver.rtol="))

    def command(self) -> str:
        """A one-line reproducer."""
        path = CONFIGS[self.config].relative_to(ROOT)
        return "rheoflow run " + str(path) + "".join(f" --set '{s}'" for s in self.sets) + \
            " -o /tmp/r.h5 --overwrite"


def law_sets(law: str, route: str) -> list[str]:
    """Overrides for ``law`` on ``route``: the file's own section for mu(I) (its parameters are the file's),
    the law's defaults otherwise (a switch of law replaces the section, README)."""
    if route == "exact":
        reg = "{kind: none}"
    elif route == "limit":
        reg = f"{{kind: bercovier_engelman, scale: {LIMIT_EPS}}}"
    else:
        reg = None
    sets = []
    if law == "mu_i":
        if reg:
            sets.append(f"rheology.regularization={reg}")
    else:
        sets.append(f"rheology={{model: {law}" + (f", regularization: {reg}" if reg else "") + "}")
    if route == "exact":
        sets.append("solver.continuation=null")  # the exact route follows its own penalties (numerics.md)
    if route == "limit":
        sets.append(LIMIT_CONTINUATION)
    return sets


def heap_case(family, law, route, disc, theta, rtol, cells=(72, 80), depth=DEPTH_W, **kw) -> Case:
    sets = law_sets(law, route) + [f"geometry.theta_deg={theta}", f"solver.rtol={rtol:g}"]
    if depth:
        sets.append(depth)
    if tuple(cells) != (72, 80):
        sets.append(f"solver.cells=[{cells[0]}, {cells[1]}]")
    sets.append(f"solver.discretization={disc}")  # explicit: auto would take P1 for a yield-stress law
    labels = {"theta": theta, "cells": f"{cells[0]}x{cells[1]}", "depth": "W" if depth else "auto",
              "disc": disc, "rtol": rtol}
    return Case(family, "heap", tuple(sets), ("Q_star",), law, route, labels=labels, **kw)


def routes_of(law: str) -> tuple[tuple[str, str], ...]:
    """(route, discretisation) pairs a law can be run on: NGF's own field has neither an exact route nor
    a P1 problem (refused at validation, family ``refused``)."""
    if law == "nonlocal_fluidity":
        return (("regularised", "fv"),)
    return tuple(itertools.product(("regularised", "exact"), DISCRETIZATIONS))


def heap_cases(quick: bool) -> list[Case]:
    """Slope x rtol x route x discretisation at depth W on the paper's grid, per law."""
    slopes = {"mu_i": SLOPES, "nonlocal_fluidity": SLOPES, "drucker_prager": (21.0, 22.6, 30.0),
              "bingham": (22.6, 30.0), "herschel_bulkley": (22.6, 30.0)}
    if quick:
        slopes = {"mu_i": (21.0, 23.5, 30.0), "bingham": (22.6,), "nonlocal_fluidity": (22.6,)}
    rtols = (1e-8, 1e-12) if quick else RTOLS
    return [heap_case("heap", law, route, disc, theta, rtol)
            for law, thetas in slopes.items() for route, disc in routes_of(law)
            for theta in thetas for rtol in rtols]


def heap_grid_cases(quick: bool) -> list[Case]:
    """Grids 36 x 40 ... 288 x 320 (72 x 80 is the family ``heap``) x route x discretisation."""
    plan = {(36, 40): (21.0, 22.6, 26.0), (144, 160): (21.0, 22.6, 26.0), (288, 320): (22.6, 26.0)}
    if quick:
        plan = {(144, 160): (22.6,)}
    return [heap_case("heap_grid", "mu_i", route, disc, theta, rtol, cells)
            for cells, thetas in plan.items() for route, disc in routes_of("mu_i")
            for theta in thetas for rtol in (1e-8, 1e-12)]


def heap_auto_cases(quick: bool) -> list[Case]:
    """The automatic depth (the file's own: no ``geometry.depth``)."""
    slopes = (22.6,) if quick else (20.95, 22.6, 26.0, 32.5)
    out = [heap_case("heap_auto", "mu_i", route, disc, theta, 1e-8, depth=None)
           for route, disc in routes_of("mu_i") for theta in slopes]
    if not quick:
        out += [heap_case("heap_auto", "mu_i", route, disc, 22.6, 1e-12, depth=None)
                for route, disc in routes_of("mu_i")]
        out += [heap_case("heap_auto", "nonlocal_fluidity", "regularised", "fv", theta, 1e-8, depth=None)
                for theta in (22.6, 26.0)]
    return out


def heap_limit_cases(quick: bool) -> list[Case]:
    """Exact and eps = 1e-9 regularised, both at rtol 1e-10, on each discretisation."""
    plan = {"mu_i": (20.95, 21.0, 22.6, 26.0, 32.5), "bingham": (22.6,), "drucker_prager": (22.6,),
            "herschel_bulkley": (22.6,)}
    if quick:
        plan = {"mu_i": (22.6,)}
    return [heap_case("heap_limit", law, route, disc, theta, 1e-10)
            for law, thetas in plan.items() for theta in thetas for disc in DISCRETIZATIONS
            for route in ("exact", "limit")]


def incline_cases(quick: bool) -> list[Case]:
    """The incline (1-D, FV): law x route x rtol at 25 deg (mu(I) also at 21 and 30 deg), the limit pairs,
    and NGF with ``wall_fluidity: no_flux`` (h_stop = 0: undefined, not non-finite, issue 20 item 7)."""
    out = []
    rtols = (1e-8, 1e-12) if quick else RTOLS
    laws = ("mu_i", "bingham") if quick else LAWS
    for law in laws:
        routes = ("regularised",) if law == "nonlocal_fluidity" else ("regularised", "exact", "limit")
        thetas = (21.0, 25.0, 30.0) if law == "mu_i" and not quick else (25.0,)
        for route, theta in itertools.product(routes, thetas):
            for rtol in (1e-10,) if route == "limit" else rtols:
                sets = law_sets(law, route) + [f"geometry.theta_deg={theta}", f"solver.rtol={rtol:g}"]
                out.append(Case("incline", "incline", tuple(sets), ("Q_star",), law, route,
                                labels={"theta": theta, "rtol": rtol, "disc": "fv"}))
    if not quick:
        for rtol in (1e-8, 1e-10):
            sets = ("rheology={model: nonlocal_fluidity, wall_fluidity: no_flux}", f"solver.rtol={rtol:g}")
            out.append(Case("incline", "incline", sets, ("Q_star",), "nonlocal_fluidity",
                            labels={"theta": 25.0, "rtol": rtol, "disc": "fv", "note": "no_flux"}))
    return out


def annulus_cases(quick: bool) -> list[Case]:
    """The annular cell (1-D in r, FV), stress- and rate-driven: law x route x rtol, the limit pairs."""
    drives = {"stress": ((), "inner_wall_velocity"),
              "rate": (("geometry.inner_shear_stress=null", "geometry.inner_wall_velocity=0.05"),
                       "inner_shear_stress")}
    laws = ("mu_i",) if quick else YIELD_LAWS
    rtols = (1e-8, 1e-12) if quick else RTOLS
    out = []
    for law, (drive, (dsets, obs)) in itertools.product(laws, drives.items()):
        for route in ("regularised", "exact", "limit"):
            for rtol in (1e-10,) if route == "limit" else rtols:
                sets = law_sets(law, route) + list(dsets) + [f"solver.rtol={rtol:g}"]
                out.append(Case("annulus", "annulus", tuple(sets), (obs,), law, route,
                                labels={"drive": drive, "rtol": rtol, "disc": "fv"}))
    return out


def split_bottom_cases(quick: bool) -> list[Case]:
    """The split-bottom cell at its shipped grid 112 x 48: mu(I) route x discretisation x rtol, the limit
    pairs; Bingham both routes."""
    out = []
    rtols = (1e-8, 1e-10) if quick else RTOLS
    for (route, disc), rtol in itertools.product(routes_of("mu_i"), rtols):
        out.append(split_case("mu_i", route, disc, rtol))
    if not quick:
        out += [split_case("mu_i", "limit", disc, 1e-10) for disc in DISCRETIZATIONS]
        out += [split_case("bingham", route, disc, rtol, ("geometry.fill_height=0.05",
                                                          "geometry.disc_angular_velocity=0.05"))
                for route, disc in routes_of("bingham") for rtol in (1e-8, 1e-10)]
    return out


def split_case(law, route, disc, rtol, extra=(), cells=None, family="split_bottom") -> Case:
    sets = law_sets(law, route) + list(extra) + [f"solver.rtol={rtol:g}"]
    sets.append(f"solver.discretization={disc}")  # explicit: auto would take P1 for a yield-stress law
    if cells:
        sets.append(f"solver.cells=[{cells[0]}, {cells[1]}]")
    labels = {"cells": f"{cells[0]}x{cells[1]}" if cells else "112x48", "disc": disc, "rtol": rtol}
    return Case(family, "split_bottom", tuple(sets), OBSERVABLES["split_bottom"], law, route, labels=labels)


def ngf_split_cases(quick: bool) -> list[Case]:
    """NGF in the split-bottom cell at the shipped grid and 2x finer in both directions."""
    grids = ((112, 48),) if quick else ((112, 48), (224, 96))
    return [split_case("nonlocal_fluidity", "regularised", "fv", rtol, cells=cells, family="ngf_split")
            for cells in grids for rtol in (1e-8, 1e-10)]


def refused_cases(quick: bool) -> list[Case]:
    """What must be refused: combinations the options tree cannot run (exit 2 at validation) and slopes
    at or above arctan(mu_2) = 32.76 deg, where mu(I) cannot balance gravity at any shear rate (exit 3)."""
    no_flow = "tan(theta) >= mu_2: mu(I) < mu_2 at every I, so no shear rate balances gravity"
    out = [
        heap_case("refused", "mu_i", "regularised", "fv", 33.0, 1e-8, expect=3, why=no_flow),
        heap_case("refused", "mu_i", "exact", "p1_dual", 33.0, 1e-8, expect=3, why=no_flow),
        Case("refused", "incline", ("geometry.theta_deg=33",), ("Q_star",), expect=3, why=no_flow),
        heap_case("refused", "nonlocal_fluidity", "regularised", "p1_dual", 22.6, 1e-8, expect=2,
                  why="a law with a field of its own has no P1 problem (numerics.md, Routes and options)"),
        Case("refused", "heap", ("rheology.regularization={kind: none}", DEPTH_W), ("Q_star",), "mu_i",
             "exact", expect=2, why="the exact route follows its own penalties: solver.continuation refused"),
        Case("refused", "incline", ("solver.discretization=p1_dual",), ("Q_star",), expect=2,
             why="p1_dual on a 1-D scene"),
        Case("refused", "heap", (DEPTH_W, "solver.linear_solver=banded"), ("Q_star",), expect=2,
             why="linear_solver: banded on a 2-D grid"),
    ]
    return out[:3] if quick else out


FAMILIES = {"heap": heap_cases, "heap_grid": heap_grid_cases, "heap_auto": heap_auto_cases,
            "heap_limit": heap_limit_cases, "incline": incline_cases, "annulus": annulus_cases,
            "split_bottom": split_bottom_cases, "ngf_split": ngf_split_cases, "refused": refused_cases}


def matrix(quick: bool = False, only: tuple[str, ...] = ()) -> list[Case]:
    return [case for name, build in FAMILIES.items() if not only or name in only for case in build(quick)]


# -- running ---------------------------------------------------------------------------------------

class _Timeout(BaseException):
    """A case past ``--timeout`` (a BaseException: no ``except Exception`` inside a solve swallows it)."""


def _alarm(signum, frame):
    raise _Timeout()


def outcome(case: Case):
    """(exit code, Result or None, message) of ``rheoflow run`` on ``case`` (rheoflow.cli._run's mapping:
    a RheoflowError's exit_code, 4 for an unconverged result, 1 for anything else)."""
    import rheoflow
    from rheoflow.config import load_config
    from rheoflow.errors import RheoflowError

    try:
        result = rheoflow.run(load_config(CONFIGS[case.config], list(case.sets)))
    except RheoflowError as exc:
        return exc.exit_code, None, str(exc)
    except _Timeout:
        return 1, None, "timeout"
    except Exception as exc:  # a bug: exit 1 in the CLI
        return 1, None, f"internal error: {type(exc).__name__}: {exc}"
    return (0 if result.converged else 4), result, str(result.attrs.get("message", ""))


def run_case(case: Case, timeout: float = 0.0) -> dict:
    """One row of the table: the case, its exit code, its route attrs, its observables, its wall time."""
    if timeout:
        signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, timeout)
    start = time.perf_counter()
    try:
        code, result, message = outcome(case)
    except _Timeout:  # raised outside rheoflow.run's own handlers
        code, result, message = 1, None, "timeout"
    finally:
        if timeout:
            signal.setitimer(signal.ITIMER_REAL, 0)
    row = {"family": case.family, "law": case.law, "route": case.route, **{k: case.labels.get(k, "")
           for k in ("theta", "cells", "depth", "disc", "rtol", "drive", "note")},
           "exit": code, "expected": case.expect, "ok": code == case.expect,
           "wall_s": round(time.perf_counter() - start, 3), "message": " ".join(message.split())[:300],
           "why": case.why, "config": str(CONFIGS[case.config].relative_to(ROOT)), "sets": " ".join(case.sets),
           "command": case.command()}
    attrs = result.attrs if result is not None else {}
    for key in ("strategy", "discretization", "exact_method"):
        row[key] = attrs.get(key, "")
    diagnostics = result.diagnostics if result is not None else {}
    for name in case.observables:
        row[name] = _float(diagnostics.get(name))
    row["regularization_error"] = _float(diagnostics.get("regularization_error"))
    row["warnings"] = " | ".join(result.warnings)[:300] if result is not None else ""
    return row


def _float(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def run_matrix(cases: list[Case], timeout: float = 0.0, log=None) -> list[dict]:
    rows = []
    for i, case in enumerate(cases, 1):
        rows.append(run_case(case, timeout))
        r = rows[-1]
        if log:
            print(f"[{i}/{len(cases)}] {case.family} exit {r['exit']} (expected {r['expected']}) "
                  f"{r['wall_s']:.1f}s {case.command()}" + ("" if r["ok"] else f"  -- {r['message'][:160]}"),
                  file=log, flush=True)
    return rows


# -- checks ----------------------------------------------------------------------------------------

def relative_spread(values: list[float]) -> float:
    """(max - min) / max |value| (0 for values all zero)."""
    hi, lo = max(values), min(values)
    scale = max(abs(hi), abs(lo))
    return 0.0 if scale == 0 else (hi - lo) / scale


def tolerance_groups(cases: list[Case], rows: list[dict]) -> list[dict]:
    """Check 2, per case group with two or more converged runs at rtol <= 1e-8: the relative spread of each
    observable (a failed run of a group is a failure of check 1, not compared here)."""
    groups: dict[tuple, list[tuple[Case, dict]]] = {}
    for case, row in zip(cases, rows):
        if case.rtol is not None and case.rtol <= 1e-8 and row["exit"] == 0:
            groups.setdefault(case.group(), []).append((case, row))
    out = []
    for members in groups.values():
        if len(members) < 2:
            continue
        for name in members[0][0].observables:
            values = [row[name] for _, row in members]
            if all(math.isnan(v) for v in values):  # undefined everywhere (e.g. no band): nothing to compare
                continue
            spread = math.inf if any(math.isnan(v) for v in values) else relative_spread(values)
            out.append({"case": members[0][0].command(), "observable": name, "spread": spread,
                        "values": {f"{c.rtol:g}": row[name] for c, row in members},
                        "ok": spread <= TOL_RTOL})
    return out


def limit_pairs(cases: list[Case], rows: list[dict]) -> list[dict]:
    """Check 3: each exact case against the eps = 1e-9 regularised case of the same scene, law and
    discretisation (cases whose overrides differ only in the route's own keys)."""
    def scene(case):
        own = ("rheology", "solver.continuation")
        return (case.family, case.config, case.law) + tuple(s for s in case.sets if not s.startswith(own))

    limits = {scene(c): (c, r) for c, r in zip(cases, rows) if c.route == "limit"}
    out = []
    for case, row in zip(cases, rows):
        if case.route != "exact" or scene(case) not in limits:
            continue
        lcase, lrow = limits[scene(case)]
        for name in case.observables:
            out.append(_limit_row(case, row, lcase, lrow, name))
    return out


def _limit_row(case, row, lcase, lrow, name) -> dict:
    exact, reg, est = row[name], lrow[name], lrow["regularization_error"]
    item = {"case": case.command(), "limit_case": lcase.command(), "observable": name, "exact": exact,
            "regularised": reg, "regularization_error": est}
    if row["exit"] != 0 or lrow["exit"] != 0:
        item.update(difference=math.nan, tolerance=math.nan, ok=False, note="a run failed (check 1)")
        return item
    static = exact == 0 and (math.isinf(est) or reg == 0)  # exactly rigid; regularised: all of it creep
    tol = max(TOL_LIMIT, 2 * est if math.isfinite(est) else 0.0)
    diff = 0.0 if exact == reg else abs(exact - reg) / max(abs(exact), abs(reg))
    item.update(difference=diff, tolerance=tol, ok=static or diff <= tol,
                note="both static" if static else "")
    return item


def checks(cases: list[Case], rows: list[dict]) -> dict:
    """The three checks: failures of check 1 (rows), check 2 (groups) and check 3 (pairs)."""
    tol, lim = tolerance_groups(cases, rows), limit_pairs(cases, rows)
    return {"outcome": [r for r in rows if not r["ok"]], "tolerance": tol, "limit": lim,
            "tolerance_failures": [t for t in tol if not t["ok"]],
            "limit_failures": [p for p in lim if not p["ok"]]}


# -- the report ------------------------------------------------------------------------------------

def write_csv(rows: list[dict], path: Path) -> None:
    keys = [k for k in dict.fromkeys(k for row in rows for k in row) if k != "command"]  # config + sets
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def _g(value) -> str:
    return "" if value == "" else (f"{value:.6g}" if isinstance(value, float) else str(value))


def report(rows, found, command, elapsed) -> str:
    """docs/robustness.md: what ran, how it ended, every failure, the worst disagreements."""
    date = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = ["# Robustness matrix (issue 20)", "",
             f"Generated by `{command}` on {date} ({len(rows)} cases, {elapsed / 60:.1f} min on a shared 2-core "
             "machine); the table of every case is [robustness.csv](robustness.csv). The design and the checks "
             "are in the docstring of `benchmarks/robustness.py`; `tests/test_robustness.py` runs pieces of it "
             "(the whole under `-m slow`).", "",
             "Checks: (1) every case ends in its expected exit code (0; 2 or 3 only where the case says why: "
             "family `refused`); (2) the answers of one case at rtol <= 1e-8 agree to relative "
             f"{TOL_RTOL:g}; (3) exact and eps = {LIMIT_EPS:g} regularised answers (rtol 1e-10, continuation "
             f"1e-2 ... 1e-8 down to eps) on one discretisation agree to relative {TOL_LIMIT:g}, or to twice "
             "the regularised run's own `regularization_error` where that is larger.", "",
             "## Outcomes", "", "| family | cases | exit 0 | exit 2 | exit 3 | exit 4 | exit 1 | as expected | "
             "wall time [s] |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for fam in dict.fromkeys(r["family"] for r in rows):
        sub = [r for r in rows if r["family"] == fam]
        counts = [sum(r["exit"] == c for r in sub) for c in (0, 2, 3, 4, 1)]
        lines.append(f"| {fam} | {len(sub)} | " + " | ".join(map(str, counts)) +
                     f" | {sum(r['ok'] for r in sub)} | {sum(r['wall_s'] for r in sub):.0f} |")
    lines += ["", f"## Failures of check 1 ({len(found['outcome'])})", ""] + _failure_classes(found["outcome"])
    if found["outcome"]:
        lines += ["| exit (expected) | reproducer | message |", "| --- | --- | --- |"]
        lines += [f"| {r['exit']} ({r['expected']}) | `{r['command']}` | {r['message'][:240]} |"
                  for r in found["outcome"]]
    else:
        lines.append("None.")
    lines += _tolerance_section(found) + _limit_section(found) + _family_tables(rows)
    return "\n".join(lines) + "\n"


def _failure_classes(failed) -> list[str]:
    """The failures grouped by law, route, discretisation, exit code and message (numbers blanked), each
    class with the slopes, grids and tolerances it was seen at and its first reproducer."""
    classes: dict[tuple, list[dict]] = {}
    for r in failed:
        what = re.sub(r"(?<![A-Za-z_])[-+]?\d[\d.e+-]*", "#", r["message"])[:90]
        classes.setdefault((r["law"], r["route"], r["disc"], r["exit"], what), []).append(r)
    if not classes:
        return []
    lines = ["By class:", "", "| cases | law | route | disc | exit | slopes | grids | depth | rtol | "
             "message (numbers #) | first reproducer |", "|" + " --- |" * 11]
    for (law, route, disc, code, what), rs in sorted(classes.items(), key=lambda kv: -len(kv[1])):
        seen = [", ".join(dict.fromkeys(_g(r[k]) for r in rs if r[k] != "")) for k in ("theta", "cells", "depth", "rtol")]
        lines.append(f"| {len(rs)} | {law} | {route} | {disc} | {code} | " + " | ".join(seen) +
                     f" | {what} | `{rs[0]['command']}` |")
    return lines + ["", "Every case:", ""]


def _tolerance_section(found) -> list[str]:
    tol = sorted(found["tolerance"], key=lambda t: -t["spread"])
    lines = ["", f"## Check 2: answers across rtol <= 1e-8 ({len(tol)} groups, "
                 f"{len(found['tolerance_failures'])} above {TOL_RTOL:g})", ""]
    if not tol:
        return lines + ["No group with two converged runs."]
    lines += ["The five worst groups (every failing one is among them if there are five or fewer):", "",
              "| relative spread | observable | values by rtol | case (at its first rtol) |",
              "| --- | --- | --- | --- |"]
    shown = tol[:max(5, len(found["tolerance_failures"]))]
    lines += [f"| {t['spread']:.2e} | {t['observable']} | " +
              ", ".join(f"{k}: {v:.10g}" for k, v in t["values"].items()) + f" | `{t['case']}` |" for t in shown]
    return lines


def _limit_section(found) -> list[str]:
    lim = sorted(found["limit"], key=lambda p: -(p["difference"] if math.isfinite(p["difference"]) else 1e300))
    lines = ["", f"## Check 3: exact against eps = {LIMIT_EPS:g} ({len(lim)} pairs, "
                 f"{len(found['limit_failures'])} failing)", ""]
    if not lim:
        return lines + ["No pair."]
    lines += ["| agree | relative difference | tolerance | exact | regularised | observable | note | exact case |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {'yes' if p['ok'] else 'NO'} | {p['difference']:.2e} | {p['tolerance']:.1e} | {p['exact']:.10g} | "
              f"{p['regularised']:.10g} | {p['observable']} | {p['note']} | `{p['case']}` |" for p in lim]
    return lines


def _family_tables(rows) -> list[str]:
    cols = ("law", "route", "disc", "theta", "cells", "depth", "drive", "rtol", "exit", "strategy",
            "discretization", "exact_method", "Q_star", "band_width", "inner_wall_velocity",
            "inner_shear_stress", "wall_s", "why")
    lines = ["", "## The matrix", ""]
    for fam in dict.fromkeys(r["family"] for r in rows):
        sub = [r for r in rows if r["family"] == fam]
        used = [c for c in cols if any(_g(r.get(c, "")) not in ("", "nan") for r in sub)]
        used += ["message"] if fam == "refused" else []
        lines += [f"### {fam}", "", "| " + " | ".join(used) + " |", "|" + " --- |" * len(used)]
        lines += ["| " + " | ".join(_g(r.get(c, ""))[:200] for c in used) + " |" for r in sub]
        lines.append("")
    return lines


def _rows(args, cases, command, parser):
    """(rows, wall time, command that ran them): run the matrix, or load an earlier run's (``--load-rows``)."""
    if not args.load_rows:
        start = time.perf_counter()
        rows = run_matrix(cases, args.timeout, log=sys.stdout)
        return rows, time.perf_counter() - start, command
    saved = json.loads(Path(args.load_rows).read_text())
    if [r["command"] for r in saved["rows"]] != [c.command() for c in cases]:
        parser.error(f"--load-rows {args.load_rows}: its rows are not those of this matrix")
    return saved["rows"], saved["elapsed"], saved["command"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="a subset of a few minutes")
    p.add_argument("--write", action="store_true", help="write docs/robustness.md and docs/robustness.csv")
    p.add_argument("--only", default="", help="comma-separated families (default: all): " + ", ".join(FAMILIES))
    p.add_argument("--timeout", type=float, default=900.0, help="seconds per case (0: none; default 900)")
    p.add_argument("--csv", help="also write the table here")
    p.add_argument("--rows", help="write the rows as JSON here (to re-report with --load-rows)")
    p.add_argument("--load-rows", help="run nothing: check and report the JSON rows of an earlier run of the "
                                       "same matrix (same --quick and --only)")
    args = p.parse_args(argv)
    only = tuple(f for f in args.only.split(",") if f)
    unknown = [f for f in only if f not in FAMILIES]
    if unknown:
        p.error(f"--only: unknown families {unknown}; known: {', '.join(FAMILIES)}")
    cases = matrix(args.quick, only)
    print(f"{len(cases)} cases", flush=True)
    command = "python benchmarks/robustness.py" + "".join(
        f" {a}" for a in (["--quick"] if args.quick else []) + ([f"--only {args.only}"] if only else []) +
        ([f"--timeout {args.timeout:g}"] if args.timeout != 900 else []) + ["--write"])
    rows, elapsed, command = _rows(args, cases, command, p)
    if args.rows:
        Path(args.rows).write_text(json.dumps({"rows": rows, "elapsed": elapsed, "command": command}))
    found = checks(cases, rows)
    text = report(rows, found, command, elapsed)
    if args.csv:
        write_csv(rows, Path(args.csv))
    if args.write:
        write_csv(rows, ROOT / "docs" / "robustness.csv")
        (ROOT / "docs" / "robustness.md").write_text(text)
    print(text)
    failures = len(found["outcome"]) + len(found["tolerance_failures"]) + len(found["limit_failures"])
    print(f"{failures} failures: check 1 {len(found['outcome'])}, check 2 {len(found['tolerance_failures'])}, "
          f"check 3 {len(found['limit_failures'])}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
