"""Compare the speed of an older revision of rheoflow against the working tree, scene by scene.

    python benchmarks/compare_revisions.py REV [--rounds N] [--quick] [--scenes NAME ...] [--list]

REV (any git revision: a sha, a tag, ``HEAD~1``) is checked out into a temporary git worktree under
/tmp, which is removed at the end. Every measurement is one solve in a fresh Python interpreter:
``PYTHONPATH=<worktree>`` makes ``import rheoflow`` resolve to the old package (the installed entry
points name ``module:attribute`` targets that exist in both revisions, so they resolve to the old
code too), ``PYTHONPATH=<this repository>`` to the working tree. The child checks which package it
imported and refuses to time the wrong one.

The machine is shared and noisy, so:

- the two sides are interleaved: every round runs each scene old then new, and the rounds run one
  after the other, so a burst of load spoils one round of a few scenes, not one side of one scene;
- the best (smallest) of N rounds per side is kept: the least disturbed run;
- BLAS/OpenMP threads are pinned to 1 for both sides, identically (OPENBLAS/OMP/MKL_NUM_THREADS);
- the time is measured inside the child: ``rheoflow.run(...).wall_time_s`` (config validation,
  interpreter start and imports excluded). Because rheoflow imports FiPy, SciPy and its own solver
  modules lazily on the first solve, the child first makes one untimed warm-up solve of the same
  scene on a small grid. The start-up cost is reported in a second table: from before
  ``import rheoflow`` to the end of that warm-up solve (imports, config validation, first solve;
  the interpreter's own start is the same for both sides and left out). Where a revision moves an
  import from ``import rheoflow`` into the first solve, only this second table sees it whole.

Printed: a markdown table (scene, old and new best time, new/old, linear solves old -> new, one key
observable old vs new with its relative difference: the same answer at a different speed), and the
scenes whose ratio exceeds 1.05 ("no scene may get slower"). Rerun noisy scenes with ``--scenes``.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from rheoflow.config import assign, read_yaml  # the parent's own: --set's dotted assignment

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
THRESHOLD = 1.05
THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
MARK = "@@compare_revisions@@"


def _yaml(rel: str) -> dict:
    return read_yaml(CONFIGS / rel)


def _with(base: dict, **settings) -> dict:
    """A copy of ``base`` with keys set by dotted path (``solver__cells=...`` sets solver.cells); a
    whole section is replaced by giving its name alone (``rheology={...}``), as ``--set`` does."""
    cfg = copy.deepcopy(base)
    for key, value in settings.items():
        assign(cfg, key.replace("__", "."), copy.deepcopy(value), f"scene setting {key}")
    return cfg


@dataclass
class Scene:
    name: str
    config: dict
    observable: str          # a key of Result.diagnostics
    warmup: dict             # extra settings for the untimed warm-up solve (small grid)
    quick: bool = True       # kept by --quick


def scenes() -> list[Scene]:
    """The fixed list of scenes; config dicts built from the repository's configs."""
    incline = _yaml("inclined_plane/bagnold_glass_25deg.yaml")
    heap = _yaml("heap/jop2006_fig3.yaml")
    shear = _yaml("simple_shear/gravity_localisation.yaml")
    startup = _yaml("transient/startup_incline.yaml")
    small_1d = {"solver__cells": 20}
    small_2d = {"solver__cells": [8, 8]}
    return [
        Scene("incline mu(I) 200 cells (main job)", incline, "surface_velocity", small_1d),
        Scene("incline mu(I) 20000 cells", _with(incline, solver__cells=20000), "surface_velocity", small_1d,
              quick=False),
        Scene("incline Bingham 400 cells", _with(incline, rheology={"model": "bingham"}, solver__cells=400),
              "surface_velocity", small_1d),
        Scene("heap Fig. 3 72x80", heap, "Q_star", small_2d),
        Scene("heap Fig. 3 144x160", _with(heap, solver__cells=[144, 160]), "Q_star", small_2d, quick=False),
        Scene("heap inverse Q*=10 36x40",
              _with(heap, solver__cells=[36, 40], geometry__theta_deg=None, geometry__Q_star=10),
              "theta_deg", small_2d),
        Scene("heap Picard 24x24", _with(heap, solver__cells=[24, 24], solver__strategy="picard"), "Q_star",
              {**small_2d, "solver__rtol": 1.0e-4}),   # a Picard warm-up to 1e-8 costs as much as the scene
        Scene("simple shear + gravity (rate)", shear, "shear_stress", small_1d),
        Scene("simple shear + gravity (stress)",
              _with(shear, geometry__wall_velocity=None, geometry__shear_stress=60), "wall_velocity", small_1d),
        Scene("transient incline start-up", startup, "surface_velocity", small_1d),
        Scene("transient heap 24x24 t_end=2",
              _with(heap, solver={"backend": "fipy_transient", "cells": [24, 24], "t_end": 2.0}), "Q_star",
              small_2d),
    ]


# The child: one warm-up solve (its start-up cost is reported separately), then the timed solve.
CHILD = r"""
import time
t0 = time.perf_counter()
import json, os, sys, warnings
spec = json.loads(sys.argv[1])
import rheoflow
where = os.path.realpath(rheoflow.__file__)
root = os.path.realpath(spec["root"])
if not where.startswith(root + os.sep):
    sys.exit(f"imported rheoflow from {where}, expected under {root}")
warnings.simplefilter("ignore")
rheoflow.run(spec["warmup"])
cold = time.perf_counter() - t0
result = rheoflow.run(spec["config"])
value = result.diagnostics.get(spec["observable"])
print(spec["mark"] + json.dumps({
    "time": float(result.wall_time_s), "cold": float(cold), "converged": bool(result.converged),
    "linear_solves": int(result.attrs.get("linear_solves", -1)),
    "total_linear_solves": (int(result.attrs["total_linear_solves"])
                            if "total_linear_solves" in result.attrs else None),
    "observable": None if value is None else float(value), "package": where}))
"""


@dataclass
class Side:
    label: str
    root: Path
    runs: list = field(default_factory=list)

    def best(self):
        return min(self.runs, key=lambda r: r["time"]) if self.runs else None


def child_env(root: Path) -> dict:
    env = dict(os.environ)
    env.update(THREADS)
    env["PYTHONPATH"] = str(root)   # replaces any inherited PYTHONPATH: only this package
    env.pop("PYTHONSTARTUP", None)
    return env


def run_child(scene: Scene, side: Side, workdir: Path) -> dict:
    warmup = _with(scene.config, **scene.warmup)
    spec = {"root": str(side.root), "config": scene.config, "warmup": warmup,
            "observable": scene.observable, "mark": MARK}
    proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(spec)], cwd=workdir,
                          env=child_env(side.root), capture_output=True, text=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(MARK)]
    if proc.returncode != 0 or not lines:
        tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-5:])
        raise RuntimeError(f"{scene.name} [{side.label}] failed (exit {proc.returncode}):\n{tail}")
    return json.loads(lines[-1][len(MARK):])


def resolve(rev: str) -> str:
    out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", f"{rev}^{{commit}}"],
                         capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"compare_revisions: unknown revision {rev!r}: {out.stderr.strip()}")
    return out.stdout.strip()


def _fmt_time(t: float) -> str:
    return f"{t * 1e3:.1f} ms" if t < 1.0 else f"{t:.3f} s"


def _solves(best: dict) -> str:
    return str(best["linear_solves"])


def table(results: list[tuple[Scene, Side, Side]], rev: str, rounds: int) -> tuple[str, list]:
    lines = [f"Old = {rev[:7]} (worktree), new = working tree {ROOT}; best of {rounds} interleaved rounds, "
             f"one solve per fresh process, threads pinned to 1.", "",
             "| scene | old time | new time | new/old | linear solves old -> new | observable old vs new (rel. diff) |",
             "| --- | ---: | ---: | ---: | --- | --- |"]
    slower = []
    for scene, old, new in results:
        bo, bn = old.best(), new.best()
        if bo is None or bn is None:
            lines.append(f"| {scene.name} | {'failed' if bo is None else _fmt_time(bo['time'])} | "
                         f"{'failed' if bn is None else _fmt_time(bn['time'])} | - | - | - |")
            continue
        ratio = bn["time"] / bo["time"] if bo["time"] > 0 else math.inf
        if ratio > THRESHOLD:
            slower.append((scene.name, ratio, bo["time"], bn["time"]))
        solves = f"{_solves(bo)} -> {_solves(bn)}"
        if bo["total_linear_solves"] is not None or bn["total_linear_solves"] is not None:
            solves += f" (all solves: {bo['total_linear_solves']} -> {bn['total_linear_solves']})"
        if not (bo["converged"] and bn["converged"]):
            solves += f" [converged {bo['converged']} -> {bn['converged']}]"
        vo, vn = bo["observable"], bn["observable"]
        if vo is None or vn is None:
            obs = f"{scene.observable}: {vo} vs {vn}"
        else:
            rel = abs(vn - vo) / abs(vo) if vo != 0 else abs(vn - vo)
            obs = f"{scene.observable} {vo:.10g} vs {vn:.10g} ({rel:.1e})"
        lines.append(f"| {scene.name} | {_fmt_time(bo['time'])} | {_fmt_time(bn['time'])} | {ratio:.3f} | "
                     f"{solves} | {obs} |")
    lines += ["", "Start-up (import rheoflow + config + the first, warm-up solve of the scene on a small grid; "
              "not in the table above), best of the rounds:", "",
              "| scene | old start-up | new start-up | new/old |", "| --- | ---: | ---: | ---: |"]
    for scene, old, new in results:
        if old.runs and new.runs:
            co, cn = min(r["cold"] for r in old.runs), min(r["cold"] for r in new.runs)
            lines.append(f"| {scene.name} | {_fmt_time(co)} | {_fmt_time(cn)} | {cn / co:.3f} |")
    lines.append("")
    if slower:
        lines.append(f"Slower than {THRESHOLD}x:")
        lines += [f"- {name}: x{ratio:.3f} ({_fmt_time(to)} -> {_fmt_time(tn)})" for name, ratio, to, tn in slower]
    else:
        lines.append(f"No scene is slower than {THRESHOLD}x.")
    return "\n".join(lines), slower


def main(argv=None) -> int:
    all_scenes = scenes()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev", nargs="?", help="the old revision (e.g. f5bf2d5)")
    parser.add_argument("--rounds", type=int, default=None, help="rounds per side, best kept (default 5, --quick 2)")
    parser.add_argument("--quick", action="store_true", help="2 rounds, without the 20000-cell incline and the 144x160 heap")
    parser.add_argument("--scenes", nargs="+", metavar="TEXT",
                        help="only the scenes whose name contains one of these (case-insensitive), e.g. to rerun noisy ones")
    parser.add_argument("--list", action="store_true", help="list the scenes and exit")
    args = parser.parse_args(argv)
    if args.list:
        for s in all_scenes:
            print(f"{s.name}{'' if s.quick else '   (not in --quick)'}")
        return 0
    if not args.rev:
        parser.error("REV is required")
    rounds = args.rounds if args.rounds is not None else (2 if args.quick else 5)
    if rounds < 1:
        parser.error("--rounds must be at least 1")
    chosen = [s for s in all_scenes if s.quick or not args.quick]
    if args.scenes:
        keys = [k.lower() for k in args.scenes]
        chosen = [s for s in chosen if any(k in s.name.lower() for k in keys)]
        if not chosen:
            parser.error(f"no scene matches {args.scenes}; see --list")

    sha = resolve(args.rev)
    worktree = Path(tempfile.gettempdir()) / f"rev_{sha[:12]}_{os.getpid()}"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(worktree), sha],
                   check=True)
    try:
        with tempfile.TemporaryDirectory(prefix="compare_revisions_") as workdir:
            results = [(s, Side("old", worktree), Side("new", ROOT)) for s in chosen]
            for r in range(1, rounds + 1):
                for scene, old, new in results:
                    for side in (old, new):
                        try:
                            run = run_child(scene, side, Path(workdir))
                        except RuntimeError as exc:
                            print(exc, file=sys.stderr)
                            continue
                        side.runs.append(run)
                        print(f"round {r}/{rounds}  {scene.name:<36} {side.label}: {_fmt_time(run['time']):>10}"
                              f"  (solves {run['linear_solves']}, {scene.observable} {run['observable']})",
                              file=sys.stderr, flush=True)
            text, _ = table(results, sha, rounds)
            print(text)
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(worktree)], check=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
