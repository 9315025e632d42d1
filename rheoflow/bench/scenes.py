"""The scenes benchmarked, each a small study (the format of :mod:`rheoflow.study.schema`) plus the
reference its errors are measured against.

- ``exact``: the scene's exact solution (1-D films: the profile by quadrature of the flow curve,
  :mod:`rheoflow.geometry.profiles`); the L2 error of ``u`` is the geometry's ``l2_error``
  diagnostic, the flow rate is compared with the exact profile integrated by Gauss quadrature, the
  surface velocity with ``surface_velocity_exact``.
- ``finest``: a run on a grid twice as fine as the finest of the sweep, Newton at the sweep's
  smallest regularisation scale (the heap has no exact solution); the compared diagnostics are
  listed per scene.
"""
from __future__ import annotations

from dataclasses import dataclass, field

REG_KINDS = ["bercovier_engelman", "papanastasiou", "cap"]


@dataclass(frozen=True)
class Scene:
    name: str
    title: str
    study: dict  # base + sweep (a study mapping)
    reference: str  # "exact" or "finest"
    compare: dict = field(default_factory=dict)  # error column -> diagnostic, for "finest"
    sensitivity: dict | None = None  # base config of the regularisation-sensitivity sweep
    needs: tuple = ()  # registered components the scene needs (skipped, and said so, when absent)


def scenes(quick: bool = False) -> list[Scene]:
    cells = [25, 50, 100, 200, 400] if quick else [25, 50, 100, 200, 400, 800, 1600]
    kinds = REG_KINDS[:2] if quick else REG_KINDS
    bagnold = {"rheology": {"model": "mu_i"}, "geometry": {"kind": "inclined_plane", "theta_deg": 25.0,
                                                          "depth": 0.01}}
    bingham = {"rheology": {"model": "bingham", "yield_stress": 10.0, "plastic_viscosity": 1.0},
               "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01}}
    newtonian = {"rheology": {"model": "newtonian", "viscosity": 1.0},
                 "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01}}
    heap_cells = [[18, 20], [36, 40], [72, 80]] if quick else [[18, 20], [36, 40], [72, 80], [144, 160]]
    heap = {"rheology": {"model": "mu_i"}, "geometry": {"kind": "heap", "theta_deg": 22.6}}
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
        Scene("heap", "mu(I) heap, W = 142 d, 22.6 deg (reference: finest grid)",
              # Picard needs thousands of sweeps on this scene (physics.md 9): one coarse grid only
              {"base": heap, "sweep": {"zip": {"solver.strategy": ["newton"] * len(heap_cells) + ["picard"],
                                               "solver.cells": heap_cells + [[18, 20]]}}},
              "finest", compare={"err_flow_rate": "flow_rate", "err_surface_velocity": "surface_velocity_max"},
              sensitivity={**heap, "solver": {"cells": [36, 40]}}, needs=("geometry:heap",)),
    ]
