"""The coupled (u, g) Newton of the nonlocal fluidity law against the local mu(I) solve, side by side.

    python benchmarks/nonlocal.py [--cells 72 80] [--repeat 3]

The paper's heap (configs/heap/jop2006_fig3.yaml: W = 142 d, 22.6 deg, 72 x 80 over the full width,
automatic depth, its own solver settings) is solved with ``mu_i`` and with ``nonlocal_fluidity`` (same
mu_s, mu_2, I0; A = 0.48, g = 0 on the walls and the base), interleaved round by round, best of
``--repeat`` per law; mu(I) twice, on its default discretisation (``p1_dual``, chosen by
``solver.discretization: auto``) and on ``fv`` (NGF's). Printed per run: discretisation, Newton iterations,
linear solves, unknowns, wall time, Q*, and the ratios NGF / mu(I) (goal: time within 3x). BLAS threads should be pinned
(OPENBLAS_NUM_THREADS=1) for steady numbers; the ratios are the result on a shared machine.
"""
from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import rheoflow
from rheoflow.config import read_yaml

ROOT = Path(__file__).resolve().parents[1]


def configs(cells):
    base = read_yaml(ROOT / "configs" / "heap" / "jop2006_fig3.yaml")
    base["solver"]["cells"] = list(cells)
    base["solver"]["progress"] = False
    # the solve alone, for both laws: the regularisation-error estimate (re-solves at eps/10, on by default)
    # is a separate cost, measured by benchmarks/regularization_error.py
    base["solver"]["regularization_error"] = False
    base.pop("output", None)
    ngf = copy.deepcopy(base)
    ngf["rheology"] = {**base["rheology"], "model": "nonlocal_fluidity", "A": 0.48}
    fv = copy.deepcopy(base)  # mu(I) on FV too: the default (solver.discretization: auto) takes P1 for it
    fv["solver"]["discretization"] = "fv"
    return {"mu_i": base, "mu_i (fv)": fv, "nonlocal_fluidity": ngf}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs=2, default=[72, 80])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    runs = configs(args.cells)
    for cfg in configs([8, 8]).values():  # imports and first-call costs outside the timings
        rheoflow.run(cfg)
    best = {}
    for _ in range(args.repeat):
        for name, cfg in runs.items():
            start = time.perf_counter()
            r = rheoflow.run(cfg)
            r.elapsed = time.perf_counter() - start  # the whole run, every solve of the automatic depth
            if name not in best or r.elapsed < best[name].elapsed:
                best[name] = r
    print(f"heap {args.cells[0]} x {args.cells[1]} (full width), configs/heap/jop2006_fig3.yaml, best of {args.repeat}")
    print(f"{'law':>18} {'discretization':>14} {'iterations':>10} {'linear solves':>13} {'unknowns':>9} "
          f"{'time [s]':>9} {'Q*':>8}")
    for name, r in best.items():
        unknowns = r.u.size // 2 * len([f for f in ("u", "fluidity") if f in r.fields])
        print(f"{name:>18} {r.attrs['discretization']:>14} {r.attrs.get('total_iterations', r.iterations):>10} "
              f"{r.attrs.get('total_linear_solves', r.attrs['linear_solves']):>13} {unknowns:>9} "
              f"{r.elapsed:>9.3f} {r.diagnostics['Q_star']:>8.3f}")
    ngf = best["nonlocal_fluidity"]
    for name in ("mu_i", "mu_i (fv)"):
        local = best[name]
        print(f"NGF / {name}: time x{ngf.elapsed / local.elapsed:.2f}, linear solves x"
              f"{ngf.attrs['total_linear_solves'] / local.attrs['total_linear_solves']:.2f}")


if __name__ == "__main__":
    main()
