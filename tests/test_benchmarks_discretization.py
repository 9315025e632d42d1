"""benchmarks/discretization.py on its two coarsest grids: every configuration answers, the orders and limits
are computed from the rows, and P1 is the more accurate discretisation of the mu(I) heap (docs/discretization.md)."""
from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest

from rheoflow.solvers import dual_mesh

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("bench_discretization", ROOT / "benchmarks" / "discretization.py")
bench = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # dataclasses look the module up
spec.loader.exec_module(bench)


@pytest.fixture(scope="module")
def rows():
    return bench.measure(bench.GRIDS[:2], best_of=1)  # 18 x 20 and 36 x 40, every configuration: about 5 s


def test_every_configuration_answers_on_both_grids(rows):
    got = {(r["law"], r["configuration"], r["nx"]) for r in rows}
    assert got == {(c.law, c.name, n) for c in bench.CONFIGURATIONS for n in (18, 36)}
    assert all(r["converged"] and math.isfinite(r["value"]) and r["iterations"] > 0 for r in rows), \
        [(r["configuration"], r["nx"], r["message"]) for r in rows if not r["converged"]]
    by = {(r["configuration"], r["nx"]): r for r in rows}
    for name in ("fv_reg", "fv_exact", "fv"):
        assert by[(name, 36)]["discretization"] == "fv"
    for name in ("p1_reg", "p1_exact", "p1_exact_mirror", "p1"):
        assert by[(name, 36)]["discretization"] == "p1_dual"
    assert by[("p1_exact", 36)]["route"] == "multipliers"  # the exact P1 solve answered, not a fallback
    assert by[("fv_reg", 36)]["regularization_error"] > 0 and math.isnan(by[("fv_exact", 36)]["regularization_error"])


def test_the_experiment_moves_p1_and_leaves_the_module_as_it_was(rows):
    by = {(r["configuration"], r["nx"]): r["value"] for r in rows}
    assert dual_mesh._unloaded is not None and dual_mesh._unloaded.__name__ == "_unloaded"
    assert abs(by[("p1_exact_mirror", 36)] / by[("p1_exact", 36)] - 1) > 1e-3
    # Newtonian: the surface nodes bring P1 onto FV's answer (the strip's shear is no longer dropped)
    assert abs(by[("p1_mirror", 36)] / by[("fv", 36)] - 1) < abs(by[("p1", 36)] / by[("fv", 36)] - 1) / 10


def test_orders_are_computed_and_p1_is_closer_to_the_limit_than_fv_at_36x40(rows):
    summary = bench.summarise(rows)
    mu_i = {name: s for (law, name), s in summary.items() if law == "mu_i"}
    for s in mu_i.values():
        e18, e36 = s["errors"]
        assert s["orders"][1] == pytest.approx(math.log2(e18 / e36))
        assert math.isnan(s["orders"][0]) and math.isnan(s["richardson_limit"])  # two grids: no limit yet
    for route in ("reg", "exact"):
        assert mu_i[f"p1_{route}"]["errors"][1] < mu_i[f"fv_{route}"]["errors"][1] / 5


def test_richardson_recovers_order_and_limit_of_a_quadratic_sequence():
    assert bench.richardson([19.0 + 4.0, 19.0 + 1.0, 19.0 + 0.25]) == pytest.approx((2.0, 19.0))
    assert all(math.isnan(x) for x in bench.richardson([1.0, 2.0, 1.5]))  # not monotone: no order


def test_write_outputs_renders_page_csv_and_figure(rows, tmp_path):
    pytest.importorskip("matplotlib")
    bench.write_outputs(rows, bench.GRIDS[:2], tmp_path)
    text = (tmp_path / "discretization.md").read_text()
    assert "| P1, exact | 36 x 40 | 19.16123 |" in text and "## Reading" in text
    back = bench.read_csv(tmp_path / "figures" / "discretization.csv")
    assert [(r["configuration"], r["nx"], r["value"], r["converged"]) for r in back] == \
        [(r["configuration"], r["nx"], r["value"], r["converged"]) for r in rows]
    assert (tmp_path / "figures" / "discretization_work_precision.png").read_bytes()[:4] == b"\x89PNG"
