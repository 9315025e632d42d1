"""Newton against Picard on the 1-D Bagnold scene, measured side by side in one run.

    python benchmarks/inclined_plane.py [--cells 200 2000] [--repeat 3]

For each grid: wall time (best of ``--repeat``), nonlinear iterations, linear solves, relative
residual and L2 error against the exact Bagnold profile, for both strategies, and the Picard/Newton
ratios. Also times ``rheoflow --help`` (a fresh interpreter) against ``python -c pass``.
Absolute times drift on a shared machine; the ratios are the result.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time

import rheoflow
from timing import best_run


def command_time(argv, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[200, 2000])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rheoflow.run(None, ["solver.cells=10"])  # import FiPy once, outside the timings
    print(f"{'cells':>6} {'strategy':>8} {'iter':>6} {'solves':>7} {'residual':>9} {'L2 error':>9} {'time [s]':>9}")
    for cells in args.cells:
        rows = {}
        for strategy in ("newton", "picard"):
            config = {"solver": {"cells": cells, "strategy": strategy, "rtol": 1e-10}}
            rows[strategy] = best_run(config, args.repeat)
            t, r = rows[strategy]
            print(f"{cells:>6} {strategy:>8} {r.iterations:>6} {r.attrs['linear_solves']:>7} {r.residual:>9.1e} "
                  f"{r.diagnostics['l2_error']:>9.2e} {t:>9.4f}")
        (tn, rn), (tp, rp) = rows["newton"], rows["picard"]
        print(f"{cells:>6}   picard/newton: time x{tp / tn:.1f}, linear solves x"
              f"{rp.attrs['linear_solves'] / rn.attrs['linear_solves']:.1f}")
    t_help = command_time([sys.executable, "-m", "rheoflow.cli", "--help"], args.repeat)
    t_bare = command_time([sys.executable, "-c", "pass"], args.repeat)
    print(f"rheoflow --help: {t_help:.3f} s ({t_help / t_bare:.1f} x a bare interpreter start, {t_bare:.3f} s)")


if __name__ == "__main__":
    main()
