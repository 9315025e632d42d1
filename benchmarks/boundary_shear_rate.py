"""The cell shear rate beside a free surface or traction face against exact or fine-grid values: the
table of docs/numerics.md, "The cell shear rate at a free surface or traction face".

    python benchmarks/boundary_shear_rate.py [--heap] [--exact-heap]

Always: the incline's top cells against the Bagnold closed form (mu(I), 20-800 cells; the top cell's I and
ill-posed flag at 22 and 30.3 deg) and the stress-driven annulus's inner cell against the quadrature rate
(mu(I), Bingham, Newtonian, 25-400 cells). ``--heap``: the heap's (22.6 deg, depth W) FV top row against
576 x 640 at the same (y, depth), middle half of the channel (about 30 s). ``--exact-heap``: the exact
(P1 dual-mesh) top row against P1 288 x 320, shipped solver section (about 1 min). Run it on two
revisions to see the change.
"""
from __future__ import annotations

import argparse
import math

import numpy as np

import rheoflow
from rheoflow.config import load_config
from rheoflow.schema import G

MU_S, MU_2, I0 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279
D, PHI, H = 0.53e-3, 0.6, 0.01
RI, RO, P_ANNULUS = 0.02, 0.04, 100.0
W = 0.07526
HEAP_CONFIG = "configs/heap/jop2006_fig3.yaml"


def incline():
    for theta in (22.0, 25.0, 30.3):
        t = math.tan(math.radians(theta))
        i_theta = I0 * (t - MU_S) / (MU_2 - t)
        for n in (20, 80, 320, 800):
            r = rheoflow.run({"geometry": {"theta_deg": theta, "depth": H}, "solver": {"cells": n}})
            z = r.mesh["z"]
            exact = i_theta / D * np.sqrt(PHI * G * math.cos(math.radians(theta)) * (H - z[-5:]))
            ratios = " ".join(f"{v:.5f}" for v in (r.fields["shear_rate"][-5:] / exact)[::-1])
            print(f"incline {theta:4.1f} deg {n:4d} cells: rate / Bagnold, top cell down: {ratios}; top I "
                  f"{r.fields['inertial_number'][-1]:.6g} (I_theta {i_theta:.6g}), ill posed "
                  f"{int(r.fields['ill_posed'][-1])}")


def annulus():
    for model, params, tau_i in (("mu_i", {"regularization": {"scale": 1e-9}}, 50.0),
                                 ("bingham", {"yield_stress": 20.0, "plastic_viscosity": 0.5,
                                              "regularization": {"scale": 1e-9}}, 40.0),
                                 ("newtonian", {"viscosity": 0.7}, 30.0)):
        config = {"rheology": {"model": model, **params}, "geometry": {
            "kind": "annular_shear", "inner_radius": RI, "outer_radius": RO, "pressure": P_ANNULUS,
            "inner_shear_stress": tau_i}, "solver": {"rtol": 1e-11}}
        law = load_config(config).build_rheology().unregularised()
        for n in (25, 100, 400):
            config["solver"]["cells"] = n
            r = rheoflow.run(config)
            rates = law.shear_rate(tau_i * (RI / r.mesh["r"][:2]) ** 2, np.full(2, P_ANNULUS))
            print(f"annulus {model:9s} {n:3d} cells: inner cell rate / quadrature "
                  f"{r.fields['shear_rate'][0] / rates[0]:.6f}, second {r.fields['shear_rate'][1] / rates[1]:.6f}")


def heap(cells, exact):
    if exact:  # the P1 multipliers
        return rheoflow.run(HEAP_CONFIG, overrides=[f"geometry.depth={W}", "rheology.regularization={kind: none}",
                                                    "solver.continuation=null", "solver.discretization=p1_dual",
                                                    f"solver.cells=[{cells[0]}, {cells[1]}]"])
    return rheoflow.run({"geometry": {"kind": "heap", "width": W, "theta_deg": 22.6, "symmetry": True, "depth": W},
                         "solver": {"cells": list(cells), "rtol": 1e-10}})


def heap_rows(exact):
    reference = (288, 320) if exact else (576, 640)
    ref = heap(reference, exact)
    yr, zr, Ir = ref.mesh["y"], ref.mesh["z"], ref.fields["inertial_number"]
    print(f"heap {'exact' if exact else 'FV'} reference {reference}: {ref.attrs.get('exact_method', 'regularised')}")
    for cells in ((36, 40), (72, 80), (144, 160)):
        r = heap(cells, exact)
        y, z, I = r.mesh["y"], r.mesh["z"], r.fields["inertial_number"]
        middle = np.abs(y - W / 2) < W / 4  # near the walls I -> inf at the surface (P -> 0, du/dy > 0)
        for row, name in ((-1, "top"), (-2, "second")):
            column = np.array([np.interp(z[row], zr, Ir[j]) for j in range(len(yr))])
            ratio = I[middle, row] / np.interp(y, yr, column)[middle]
            print(f"  {cells[0]} x {cells[1]} {name} row: I / reference at the same point, median "
                  f"{np.median(ratio):.4f} (range {ratio.min():.4f}..{ratio.max():.4f}; "
                  f"{r.attrs.get('exact_method', 'regularised')})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--heap", action="store_true")
    parser.add_argument("--exact-heap", action="store_true")
    args = parser.parse_args()
    incline()
    annulus()
    if args.heap:
        heap_rows(exact=False)
    if args.exact_heap:
        heap_rows(exact=True)


if __name__ == "__main__":
    main()
