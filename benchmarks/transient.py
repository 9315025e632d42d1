"""Transient start-up to steady state against the steady Newton solve of the same grid, side by side.

    python benchmarks/transient.py [--cells 100 400] [--depth-d 19] [--repeat 3]

The scene is the mu(I) layer on a 25 deg incline (physics.md 7), started from rest with the
``fipy_transient`` backend (BDF2 and backward Euler, adaptive steps, stop at a relative steady
residual of 1e-9) and solved directly with the steady ``fipy`` Newton backend (eps continuation).
For each grid: wall time (best of ``--repeat``), steps, rejected steps, linear solves, the
difference of the two answers, the transient/steady ratios, and the step sizes the controller chose
(smallest, largest, and a few quantiles, in units of (h/d)^1.5 sqrt(d/g)).
Absolute times drift on a shared machine; the ratios are the result.
"""
from __future__ import annotations

import argparse
import math

import numpy as np

import rheoflow
from timing import best_run
from rheoflow.schema import G

D = 0.53e-3


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[100, 400])
    parser.add_argument("--depth-d", type=float, default=19.0, help="layer depth in grain diameters")
    parser.add_argument("--time-rtol", type=float, default=1e-5)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    h = args.depth_d * D
    unit = (h / D) ** 1.5 * math.sqrt(D / G)
    scene = {"geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": h}}
    rheoflow.run(None, ["solver.cells=10"])  # import FiPy once, outside the timings
    print(f"mu(I) start-up, h = {args.depth_d:g} d, time unit (h/d)^1.5 sqrt(d/g) = {unit:.4g} s, "
          f"time_rtol = {args.time_rtol:g}")
    print(f"{'cells':>6} {'run':>15} {'steps':>6} {'rejected':>8} {'solves':>7} {'t_final/unit':>12} "
          f"{'|u-u_steady|/|u|':>16} {'time [s]':>9}")
    for cells in args.cells:
        ts, rs = best_run({**scene, "solver": {"backend": "fipy", "cells": cells}}, args.repeat)
        print(f"{cells:>6} {'steady newton':>15} {'':>6} {'':>8} {rs.attrs['linear_solves']:>7} {'':>12} "
              f"{'':>16} {ts:>9.4f}")
        for scheme in ("bdf2", "backward_euler"):
            config = {**scene, "solver": {"backend": "fipy_transient", "scheme": scheme, "cells": cells,
                                          "t_end": 100 * unit, "time_rtol": args.time_rtol,
                                          "steady_rtol": 1e-9, "progress": False}}
            tt, rt = best_run(config, args.repeat)
            a = rt.attrs
            diff = np.linalg.norm(rt.u - rs.u) / np.linalg.norm(rs.u)
            rejected = a["rejected_steps_error"] + a["rejected_steps_newton"]
            print(f"{cells:>6} {scheme:>15} {a['steps']:>6} {rejected:>8} {a['linear_solves']:>7} "
                  f"{a['t_final'] / unit:>12.2f} {diff:>16.2e} {tt:>9.4f}")
            dt = rt.time["dt"][1:] / unit
            q = np.quantile(dt, [0.1, 0.5, 0.9])
            print(f"{'':>6} {'':>15} transient/steady: time x{tt / ts:.1f}, linear solves "
                  f"x{a['linear_solves'] / rs.attrs['linear_solves']:.1f}; dt/unit min {dt.min():.2e}, "
                  f"10/50/90% {q[0]:.2e}/{q[1]:.2e}/{q[2]:.2e}, max {dt.max():.2e}")


if __name__ == "__main__":
    main()
