"""The solver's routes and options (rheoflow.solvers.options; docs/numerics.md, "Routes and options"):
every option a route does not use is refused at validation naming both keys, the discretisation is a
choice of its own recorded in every result, and the exact solve never answers with another
discretisation's solution."""
import dataclasses

import numpy as np
import pytest

import rheoflow
from rheoflow.config import load_config
from rheoflow.errors import ConfigError

EXACT = {"kind": "none"}
HEAP = {"kind": "heap", "theta_deg": 22.6, "depth": 0.07526}
INCLINE = {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01}


def config(solver, regularization=None, geometry=INCLINE, model="mu_i"):
    rheology = {"model": model, **({"regularization": regularization} if regularization else {})}
    return {"rheology": rheology, "geometry": geometry, "solver": solver}


REFUSED = [  # (config, what the one line names)
    (config({"continuation": [1e-2, 1e-4]}, EXACT), ["solver.continuation", "rheology.regularization.kind: none",
                                                    "--set solver.continuation=null"]),
    (config({"sequencing": True}, EXACT), ["solver.sequencing", "rheology.regularization.kind: none"]),
    (config({"linearization": "primal"}, EXACT), ["solver.linearization", "rheology.regularization.kind: none"]),
    (config({"elimination": True}, EXACT), ["solver.elimination", "rheology.regularization.kind: none"]),
    (config({"regularization_error_method": "tangent"}, EXACT), ["solver.regularization_error_method", "kind: none"]),
    (config({"strategy": "picard"}, EXACT), ["solver.strategy: picard", "rheology.regularization.kind: none"]),
    (config({"strategy": "picard", "linear_solver": "superlu"}), ["solver.linear_solver", "solver.strategy: picard"]),
    (config({"strategy": "picard", "linearization": "primal_dual"}), ["solver.linearization", "solver.strategy: picard"]),
    (config({"strategy": "picard", "line_search": False}), ["solver.line_search", "solver.strategy: picard"]),
    (config({"strategy": "picard", "sequencing": True}), ["solver.sequencing", "solver.strategy: picard"]),
    (config({"discretization": "p1_dual", "strategy": "picard", "cells": [16, 20]}, geometry=HEAP),
     ["solver.discretization: p1_dual", "picard"]),
    (config({"discretization": "p1_dual", "elimination": True, "cells": [16, 20]}, geometry=HEAP),
     ["solver.elimination: true", "solver.discretization: p1_dual"]),
    (config({"discretization": "p1_dual"}), ["solver.discretization: p1_dual", "inclined_plane is 1-D"]),
    (config({"linearization": "primal_dual"}, model="newtonian"), ["solver.linearization: primal_dual", "yield"]),
    (config({"linear_solver": "banded", "cells": [16, 20]}, geometry=HEAP), ["solver.linear_solver: banded",
                                                                             "heap is 2-D"]),
]


@pytest.mark.parametrize("data, names", REFUSED, ids=lambda v: str(v)[:60] if isinstance(v, dict) else None)
def test_an_option_its_route_cannot_use_is_refused_in_one_line_naming_both_keys(data, names):
    with pytest.raises(ConfigError) as info:
        load_config(data)
    text = str(info.value)
    assert "\n" not in text
    for name in names:
        assert name in text, (name, text)


@pytest.mark.parametrize("solver, regularization", [
    ({"sequencing": False, "elimination": False, "regularization_error": False}, EXACT),  # what the route does anyway
    ({"continuation": None, "linearization": "auto"}, EXACT),  # set back to the defaults
    ({"strategy": "picard", "linear_solver": "auto", "sequencing": "auto"}, None),
    ({"discretization": "fv"}, EXACT),
])
def test_options_that_ask_for_nothing_the_route_lacks_are_accepted(solver, regularization):
    load_config(config(solver, regularization))


def test_the_cli_refuses_with_exit_2_before_writing(cli, tmp_path):
    out = tmp_path / "r.h5"
    code, _, err = cli("run", "configs/heap/jop2006_fig3.yaml", "--set", "rheology.regularization.kind=none",
                       "-o", out)
    assert code == 2 and "solver.continuation" in err and "kind: none" in err and not out.exists()


def test_every_route_records_its_strategy_and_discretization():
    incline = rheoflow.run(config({"cells": 40}))
    picard = rheoflow.run(config({"cells": 40, "strategy": "picard"}))
    exact = rheoflow.run(config({"cells": 40}, EXACT))
    assert (incline.attrs["strategy"], incline.attrs["discretization"]) == ("newton", "fv")
    assert (picard.attrs["strategy"], picard.attrs["discretization"]) == ("picard", "fv")
    assert (exact.attrs["strategy"], exact.attrs["discretization"]) == ("exact", "fv")
    for discretization in ("fv", "p1_dual"):
        heap = rheoflow.run(config({"cells": [16, 20], "discretization": discretization}, EXACT, HEAP))
        assert heap.converged and heap.attrs["discretization"] == discretization
    transient = rheoflow.run(config({"backend": "fipy_transient", "cells": 20, "t_end": 0.01}))
    assert transient.attrs["discretization"] == "fv"
    closed_form = rheoflow.run("configs/simple_shear/rheometer_rate.yaml")
    assert closed_form.attrs["discretization"].startswith("none")


def test_the_regularised_route_runs_on_either_discretisation_and_its_eps_limit_is_that_discretisations_exact_answer():
    """On one discretisation the exact solve and the vanishing-regularisation limit are one answer; across
    the two they differ by the discretisation error (3 % at this grid). The regularisation-error estimate
    of P1 is its distance to the exact P1 answer."""
    down = {"continuation": [1e-1, 1e-3, 1e-5, 1e-7], "rtol": 1e-10}
    for d in ("fv", "p1_dual"):
        exact = heap_exact(d, 1e-10)
        limit = rheoflow.run(config({"cells": [36, 40], "discretization": d, "regularization_error": False, **down},
                                    {"scale": 1e-9}, HEAP))
        shipped = rheoflow.run(config({"cells": [36, 40], "discretization": d}, {"scale": 1e-5}, HEAP))
        assert limit.converged and limit.attrs["discretization"] == d and limit.attrs["strategy"] == "newton"
        q_exact = exact.diagnostics["Q_star"]
        assert limit.diagnostics["Q_star"] == pytest.approx(q_exact, rel=1e-5), d
        true = abs(shipped.diagnostics["Q_star"] / q_exact - 1)
        assert 1 / 3 < shipped.diagnostics["regularization_error"] / true < 3, (d, true)
    fv, p1 = (heap_exact(d, 1e-10).diagnostics["Q_star"] for d in ("fv", "p1_dual"))
    assert abs(fv / p1 - 1) > 1e-2


def test_auto_takes_p1_for_a_yield_stress_law_on_a_uniform_grid_and_fv_elsewhere_saying_why():
    cases = [  # (solver, geometry, model, chosen, a word of the reason)
        ({"cells": [16, 20]}, HEAP, "mu_i", "p1_dual", "yield-stress law"),
        ({"cells": [16, 20]}, HEAP, "newtonian", "fv", "no yield stress"),
        ({"cells": [16, 20]}, {**HEAP, "surface_grading": 2.0}, "mu_i", "fv", "graded grid"),
        ({"cells": [16, 20], "elimination": True}, HEAP, "mu_i", "fv", "solver.elimination"),
        ({"cells": [16, 20], "strategy": "picard"}, HEAP, "mu_i", "fv", "picard"),
        ({"cells": [400, 201]}, HEAP, "mu_i", "fv", "40200 cells, above 40000"),  # the half channel solved
        ({"cells": 40}, INCLINE, "mu_i", "fv", "1-D grid"),
    ]
    from rheoflow.solvers.options import chosen_discretization

    for solver, geometry, model, chosen, why in cases:
        cfg = load_config(config(solver, geometry=geometry, model=model))
        scene = cfg.geometry.cls(cfg.geometry.params, cfg.material)
        problem = scene.problem(cfg.build_rheology(), cfg.cells())
        name, reason = chosen_discretization(cfg.solver.params, problem)
        assert (name, why in reason, reason.startswith("auto: " + name)) == (chosen, True, True), (solver, reason)
    r = rheoflow.run(config({"cells": [16, 20]}, geometry=HEAP))
    assert r.attrs["discretization"] == "p1_dual" and r.attrs["discretization_choice"].startswith("auto: p1_dual")
    assert "on p1_dual (auto)" in r.summary()
    given = rheoflow.run(config({"cells": [16, 20], "discretization": "fv"}, geometry=HEAP))
    assert given.attrs["discretization_choice"] == "given (solver.discretization)"


def test_a_re_solve_records_the_choice_of_the_solve_it_re_solves():
    cfg = load_config(config({"cells": [16, 20]}, geometry=HEAP))
    scene = cfg.geometry.cls(cfg.geometry.params, cfg.material)
    law = cfg.build_rheology()
    problem = scene.problem(law, cfg.cells())
    solver = cfg.solver.cls(cfg.solver.params)
    first = solver.solve(problem)
    finer = dataclasses.replace(problem, rheology=law.with_eps(law.regularization.eps / 10))
    again = solver.resolve(finer, initial=first.fields["u"], previous=law)
    assert again.converged and again.attrs["discretization"] == first.attrs["discretization"] == "p1_dual"
    assert again.attrs["discretization_choice"] == first.attrs["discretization_choice"]
    assert again.attrs["discretization_choice"].startswith("auto: p1_dual")


def test_p1_primal_dual_and_primal_newton_reach_one_answer_the_primal_dual_in_fewer_steps():
    runs = {lin: rheoflow.run(config({"cells": [36, 40], "discretization": "p1_dual", "linearization": lin,
                                      "regularization_error": False}, geometry=HEAP))
            for lin in ("primal", "primal_dual")}
    pd, primal = runs["primal_dual"], runs["primal"]
    assert pd.converged and primal.converged and "dual triangle variable" in pd.attrs["newton_linearization"]
    assert pd.diagnostics["Q_star"] == pytest.approx(primal.diagnostics["Q_star"], rel=1e-9)
    assert pd.iterations < 0.7 * primal.iterations, (pd.iterations, primal.iterations)  # measured 21 vs 51 at 72 x 80


def test_p1_refuses_a_law_with_fields_of_its_own_in_one_line(cli, tmp_path):
    code, _, err = cli("run", "--set", "geometry.kind=heap", "--set", "geometry.depth=0.02",
                       "--set", "rheology.model=nonlocal_fluidity", "--set", "solver.cells=[16, 20]",
                       "--set", "solver.discretization=p1_dual", "-o", tmp_path / "n.h5")
    assert code == 2 and "p1_dual" in err and "fields of its own" in err and not (tmp_path / "n.h5").exists()


@pytest.mark.parametrize("discretization, order", [("fv", 1.9), ("p1_dual", 1.1)])
def test_observed_order_of_each_discretisation_on_the_newtonian_heap(discretization, order):
    """Q of a Newtonian heap on three grids: FV converges at second order (measured 2.00); P1 at first
    order (1.31, 1.18), as it drops the lateral shear of the half-cell strip between its top nodes and
    the free surface (docs/numerics.md, 'Observed orders'). Both towards the same limit."""
    import math

    q = [rheoflow.run({"rheology": {"model": "newtonian"}, "geometry": HEAP,
                       "solver": {"cells": list(c), "discretization": discretization, "rtol": 1e-11}}
                      ).diagnostics["flow_rate"] for c in ((16, 20), (32, 40), (64, 80))]
    d1, d2 = q[0] - q[1], q[1] - q[2]
    observed = math.log2(d1 / d2)
    assert order < observed < (2.1 if discretization == "fv" else 1.6), (q, observed)
    assert abs(q[2] / 0.13781 - 1) < (2e-3 if discretization == "fv" else 1.5e-2)


def heap_exact(discretization, rtol, cells=(36, 40), **solver):
    return rheoflow.run(config({"cells": list(cells), "rtol": rtol, "discretization": discretization, **solver},
                               EXACT, HEAP))


def test_the_p1_exact_heap_gives_one_answer_at_every_tolerance():
    """The multiplier loop settles to the last penalty's round-off where rtol lies below it, instead of
    running out of updates and answering with the FV problem's solution (3 % away at this grid)."""
    runs = {rtol: heap_exact("p1_dual", rtol) for rtol in (1e-8, 1e-10, 1e-12)}
    q = {rtol: r.diagnostics["Q_star"] for rtol, r in runs.items()}
    for rtol, r in runs.items():
        assert r.converged and r.attrs["exact_method"] == "multipliers" and r.attrs["discretization"] == "p1_dual"
        assert q[rtol] == pytest.approx(q[1e-8], rel=1e-6), q
    assert "round-off floor" in runs[1e-12].attrs["message"]
    fv = heap_exact("fv", 1e-10)
    assert fv.converged and fv.attrs["discretization"] == "fv"
    assert abs(fv.diagnostics["Q_star"] / q[1e-8] - 1) > 1e-2  # another discrete problem: it is not the answer


def test_a_p1_exact_solve_that_fails_ends_unconverged_naming_it_not_with_the_fv_answer(cli, tmp_path):
    failed = heap_exact("p1_dual", 1e-10, max_iterations=15)
    assert not failed.converged and failed.attrs["discretization"] == "p1_dual"
    assert failed.attrs["message"].startswith("p1_dual multipliers:")
    assert "path following" not in failed.attrs["message"]
    code, _, err = cli("run", "--set", "geometry.kind=heap", "--set", "geometry.depth=0.07526",
                       "--set", "rheology.regularization.kind=none", "--set", "solver.cells=[36, 40]",
                       "--set", "solver.discretization=p1_dual", "--set", "solver.max_iterations=15",
                       "-o", tmp_path / "f.h5")
    assert code == 4 and "p1_dual multipliers" in err


def test_auto_sizes_its_banded_solver_on_every_grid_of_a_sequence():
    """NGF on the heap sequenced from 4 cells per axis: the band grows from grid to grid (it was capped at
    the coarsest matrix's size: 'bandwidth 55 exceeds 50'); the answer is the unsequenced one's."""
    ngf = {"model": "nonlocal_fluidity"}
    base = {"rheology": ngf, "geometry": {**HEAP, "depth": 0.03}, "solver": {"cells": [24, 32], "rtol": 1e-10}}
    direct = rheoflow.run(base)
    sequenced = rheoflow.run({**base, "solver": {**base["solver"], "sequencing": True, "sequencing_coarsest": 4}})
    assert direct.converged and sequenced.converged and sequenced.attrs["sequencing"] != "off"
    assert np.max(np.abs(sequenced.u - direct.u)) <= 1e-6 * np.max(np.abs(direct.u))


def test_p1_is_grid_sequenced_to_its_direct_answer_carrying_its_triangles_dual_variable():
    from rheoflow.solvers.dual_mesh import DualMesh

    base = {"geometry": HEAP, "solver": {"cells": [48, 40], "discretization": "p1_dual", "rtol": 1e-10,
                                         "regularization_error": False}}
    direct = rheoflow.run({**base, "solver": {**base["solver"], "sequencing": False}})
    sequenced = rheoflow.run({**base, "solver": {**base["solver"], "sequencing": True, "sequencing_coarsest": 6}})
    assert direct.converged and sequenced.converged and sequenced.attrs["discretization"] == "p1_dual"
    grids = sequenced.attrs["sequencing"].split(", ")
    assert len(grids) == 3 and grids[-1].startswith("24x40:"), grids  # the half channel, 2 coarser grids
    assert np.max(np.abs(sequenced.u - direct.u)) <= 1e-8 * np.max(np.abs(direct.u))
    # the carried dual variable: a field smooth within each family of corner triangles comes back to
    # within the interpolation error, a linear one exactly
    cfg = load_config(config({"cells": [12, 10]}, geometry=HEAP))
    scene = cfg.geometry.cls(cfg.geometry.params, cfg.material)
    coarse, fine = (DualMesh(scene.problem(cfg.build_rheology(), cells)) for cells in ((6, 10), (12, 20)))
    def linear(mesh):  # 2 y + 3 z at the rectangle centres, for each of the four families
        y, z = mesh._rectangles
        return np.tile(np.add.outer(2.0 * y, 3.0 * z).ravel(), 4)

    def within(fine_points, coarse_points):
        return (fine_points >= coarse_points[0]) & (fine_points <= coarse_points[-1])

    moved = fine.resample_elements(linear(coarse)[None], coarse)[0]
    inside = np.tile(np.logical_and.outer(*(within(f, c) for f, c in zip(fine._rectangles, coarse._rectangles)))
                     .ravel(), 4)  # beyond the outer centres it is held constant
    assert inside.sum() > len(inside) / 2
    assert np.allclose(moved[inside], linear(fine)[inside], rtol=0, atol=1e-12)


class _Law:  # a level of the toy continuation: its eps and the answer there, log10(eps)
    def __init__(self, eps):
        self.regularization = type("Reg", (), {"eps": eps})()

    def with_eps(self, eps):
        return _Law(eps)


class _Toy:
    """R(x; eps) = x - log10(eps); the iteration reaches the answer of a level only from within 1 of it
    (a step too large in eps stalls, as NGF's Newton does on the fine split-bottom cell)."""

    coupled = False
    unit, stall_reduction, stall_window, line_search_failed = "steps", 0.5, 3, False
    stagnation_window = None

    def residual(self, x, law):
        return np.array([x[0] - np.log10(law.regularization.eps)])

    def reference_norm(self, law):
        return 1.0

    def residual_floor(self, x, law):
        return 0.0

    def start(self, x, law):
        return abs(self.residual(x, law)[0])

    def step(self, x, law):
        r = self.residual(x, law)[0]
        x = x - r if abs(r) <= 1 else x.copy()
        return x, abs(self.residual(x, law)[0]), 1

    def restart(self, x, law):
        self.restarted = law.regularization.eps


def test_a_stalling_continuation_level_is_replaced_by_half_steps_from_the_last_converged_answer():
    from rheoflow.solvers.continuation import continuation
    from rheoflow.solvers.routes import halfway

    toy = _Toy()
    levels = [_Law(1e-1), _Law(1e-5)]
    plain_x, plain = continuation(toy, levels, np.array([-1.0]), toy, 1e-12, 1e-12, 50)
    assert not plain.converged and "no convergence in 50" in plain.message  # without step control
    x, rec = continuation(toy, levels, np.array([-1.0]), toy, 1e-12, 1e-12, 50, between=halfway)
    assert rec.converged and x[0] == pytest.approx(-5.0)
    inserted = [law.regularization.eps for law in rec.inserted]
    assert inserted == pytest.approx([1e-3, 1e-2, 1e-4])  # halfway, then halfway again where still too far
    assert toy.restarted == pytest.approx(1e-3)  # the last retry: from the converged 1e-3 answer


@pytest.mark.slow
def test_ngf_on_the_split_bottom_cell_converges_on_grids_twice_as_fine():
    """Issue 20: 192 x 64 (twice the study's NGF grid both ways) stalled at 200 Newton iterations with the
    hundredfold steps in eps; the step control halves the step that stalls (measured: 87 iterations, one
    level put in at 1e-4 sqrt(g/d))."""
    r = rheoflow.run("configs/split_bottom/mu_i_fenistein.yaml",
                     ["rheology={model: nonlocal_fluidity}", "solver.cells=[192, 64]"])
    assert r.converged and len(r.attrs["continuation_inserted"]) >= 1
    assert 0.085 < r.diagnostics["band_centre"] < 0.095 and 0.004 < r.diagnostics["band_width"] < 0.008


def test_a_first_level_that_fails_by_line_search_is_started_from_a_larger_eps():
    """The robustness matrix: NGF on the heap at 30 deg from rest at the shipped config's first level
    (1e-2 sqrt(g/d)) failed by line search (exit 4); the step control puts a level in at 1 sqrt(g/d)
    before it, and the answer is that of the default schedule, which starts at 1e-1."""
    sets = ["rheology={model: nonlocal_fluidity}", "geometry.theta_deg=30.0", "geometry.depth=0.07526",
            "solver.regularization_error=false"]
    shipped = rheoflow.run("configs/heap/jop2006_fig3.yaml", sets)
    default = rheoflow.run("configs/heap/jop2006_fig3.yaml", sets + ["solver.continuation=null"])
    assert shipped.converged and list(shipped.attrs["continuation_inserted"]) == pytest.approx([1.0])
    assert default.converged and len(default.attrs["continuation_inserted"]) == 0
    assert shipped.diagnostics["Q_star"] == pytest.approx(default.diagnostics["Q_star"], rel=1e-8)
