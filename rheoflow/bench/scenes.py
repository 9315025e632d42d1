"""The scenes benchmarked, each a small study (the format of :mod:`rheoflow.study.schema`) plus the
reference its errors are measured against.

- ``exact``: the scene's exact solution (1-D films: the profile by quadrature of the flow curve,
  :mod:`rheoflow.geometry.profiles`); the L2 error of ``u`` is the geometry's ``l2_error``
  diagnostic, the flow rate is compared with the exact profile integrated by Gauss quadrature, the
  surface velocity with ``surface_velocity_exact``.
- ``finest``: a run on a grid twice as fine as the finest of the sweep, Newton at the sweep's
  smallest regularisation scale; the compared diagnostics are listed per scene.
- ``richardson``: the compared diagnostics extrapolated to zero cell size (Richardson, with the order
  observed on three grids refined by 2, ``reference_grids``, run with ``reference_settings`` on top of
  the sweep's finest case). The heap has no exact solution and converges slowly (Q* at order ~1 from
  72 x 80 on, docs/heap.md), so a grid only twice as fine is no reference: its own error is half that
  of the grids compared. Its reference is the sequence 72 x 80 ... 288 x 320 graded 4 : 1 toward the
  free surface and the sidewalls, whose limit agrees with that of the uniform 144 x 160 ... 576 x 640
  to 1e-4 (benchmarks/heap_grid_convergence.py).
"""
from __future__ import annotations

from dataclasses import dataclass, field

REG_KINDS = ["bercovier_engelman", "papanastasiou", "cap"]


@dataclass(frozen=True)
class Scene:
    name: str
    title: str
    study: dict  # base + sweep (a study mapping)
    reference: str  # "exact", "finest" or "richardson"
    compare: dict = field(default_factory=dict)  # error column -> diagnostic, for "finest" and "richardson"
    reference_grids: tuple = ()  # "richardson": three grids, each twice as fine as the one before
    reference_settings: dict = field(default_factory=dict)  # "richardson": dotted keys set on the reference runs
    sensitivity: dict | None = None  # base config of the regularisation-sensitivity sweep
    needs: tuple = ()  # registered components the scene needs (skipped, and said so, when absent)


OFF = {"regularization_error": False}
"""The sweeps time the solve alone; the error estimate's cost is measured in
benchmarks/regularization_error.py."""


def scenes(quick: bool = False) -> list[Scene]:
    cells = [25, 50, 100, 200, 400] if quick else [25, 50, 100, 200, 400, 800, 1600]
    kinds = REG_KINDS[:2] if quick else REG_KINDS
    bagnold = {"rheology": {"model": "mu_i"}, "geometry": {"kind": "inclined_plane", "theta_deg": 25.0,
                                                          "depth": 0.01}, "solver": OFF}
    bingham = {"rheology": {"model": "bingham", "yield_stress": 10.0, "plastic_viscosity": 1.0},
               "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01}, "solver": OFF}
    newtonian = {"rheology": {"model": "newtonian", "viscosity": 1.0},
                 "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01}}
    heap_cells = [[18, 20], [36, 40], [72, 80]] if quick else [[18, 20], [36, 40], [72, 80], [144, 160]]
    # depth fixed at W: every grid discretises the same domain (an automatic depth moves with the grid)
    # and on FV: Picard has no P1 problem, and the graded reference grids are FV's (a study refuses a
    # sweep that solver.discretization: auto would answer on two discretisations)
    heap = {"rheology": {"model": "mu_i"}, "geometry": {"kind": "heap", "theta_deg": 22.6, "depth": 0.07526},
            "solver": {**OFF, "discretization": "fv"}}
    return [
        Scene("bagnold", "mu(I) incline, 25 deg (Bagnold profile)",
              {"base": bagnold, "sweep": {"zip": [{"solver.strategy": ["newton"] * len(kinds) + ["picard"],
                                                   "rheology.regularization.kind": kinds + ["bercovier_engelman"]},
                                                  {"solver.cells": cells}]}},
              "exact", sensitivity={**bagnold, "solver": {"cells": 800}}),
        Scene("newtonian_film", "Newtonian film, 25 deg (parabolic profile)",
              {"base": newtonian, "sweep": {"product": {"solver.strategy": ["newton", "picard"], "solver.cells": cells}}},
              "exact"),
        Scene("bingham_film", "Bingham film, 25 deg (plug over a parabola)",
              {"base": bingham, "sweep": {"product": {"solver.strategy": ["newton"],
                                                      "rheology.regularization.kind": kinds,
                                                      "rheology.regularization.scale": [1e-2, 1e-3, 1e-4],
                                                      "solver.cells": cells}}},
              "exact", sensitivity={**bingham, "solver": {"cells": 800}}, needs=("rheology:bingham",)),
        Scene("heap", "mu(I) heap, W = 142 d, 22.6 deg, depth W (reference: extrapolated to zero cell size)",
              # Picard needs thousands of sweeps on this scene (physics.md 9): one coarse grid only
              {"base": heap, "sweep": {"zip": {"solver.strategy": ["newton"] * len(heap_cells) + ["picard"],
                                               "solver.cells": heap_cells + [[18, 20]]}}},
              "richardson", compare={"err_flow_rate": "flow_rate", "err_surface_velocity": "surface_velocity_max"},
              reference_grids=([72, 80], [144, 160], [288, 320]),
              reference_settings={"geometry.surface_grading": 4.0, "geometry.wall_grading": 4.0,
                                  "solver.regularization_error": False},
              sensitivity={**heap, "solver": {"cells": [36, 40]}}, needs=("geometry:heap",)),
    ]
