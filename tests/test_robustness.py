"""The robustness matrix of issue 20 (benchmarks/robustness.py, docs/robustness.md).

Default suite: the cases the issue measured failing (exact heap at rtol 1e-10 and 1e-12 against 1e-8, the
23.5 deg exact heap, 30 deg at rtol 1e-12, the Bingham exact heap across rtol, the split-bottom exact solve
at rtol 1e-10), the documented refusals, and the checks' own logic. ``-m slow``: the whole matrix, one test
per family."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import robustness as rb  # noqa: E402


def run(cases):
    rows = [rb.run_case(case) for case in cases]
    for case, row in zip(cases, rows):
        assert row["exit"] == case.expect, (case.command(), row["message"])
    return rows


def assert_agree_across_rtol(cases, rows, expected_groups=1):
    groups = rb.tolerance_groups(cases, rows)
    assert len(groups) >= expected_groups
    for group in groups:
        assert group["spread"] <= rb.TOL_RTOL, group


@pytest.mark.parametrize("disc", ["p1_dual", "fv"])
def test_the_exact_heap_at_rtol_1e_10_and_1e_12_agrees_with_1e_8(disc):
    # issue 20: P1 at 1e-10 fell back to FV (19.60 against 19.06), at 144 x 160 ended in exit 4
    cases = [rb.heap_case("heap", "mu_i", "exact", disc, 22.6, rtol) for rtol in (1e-8, 1e-10, 1e-12)]
    rows = run(cases)
    assert {row["strategy"] for row in rows} == {"exact"}
    assert {row["discretization"] for row in rows} == {disc}  # never switched
    assert_agree_across_rtol(cases, rows)


def test_the_exact_heap_at_23_5_deg_converges_on_both_discretisations():
    # issue 20: "no convergence in 2 Newton iterations", exit 4, with the default rtol 1e-10
    cases = [rb.heap_case("heap", "mu_i", "exact", disc, 23.5, rtol)
             for disc in rb.DISCRETIZATIONS for rtol in (1e-8, 1e-10)]
    assert_agree_across_rtol(cases, run(cases), expected_groups=2)


def test_the_exact_heap_at_30_deg_and_rtol_1e_12_agrees_with_1e_8():
    cases = [rb.heap_case("heap", "mu_i", "exact", "p1_dual", 30.0, rtol) for rtol in (1e-8, 1e-12)]
    assert_agree_across_rtol(cases, run(cases))


@pytest.mark.parametrize("disc", ["p1_dual", "fv"])  # fv: exit 1 (no rigid face) until rigid_zones_at_rest took none
def test_the_bingham_exact_heap_does_not_depend_on_rtol(disc):
    # issue 20: 433.03 at rtol 1e-10 against 448.13 at 1e-8
    cases = [rb.heap_case("heap", "bingham", "exact", disc, 22.6, rtol) for rtol in (1e-8, 1e-10, 1e-12)]
    assert_agree_across_rtol(cases, run(cases))


def test_the_split_bottom_exact_band_at_rtol_1e_10_is_that_at_1e_8():
    # issue 20: band width 4.179 mm at rtol 1e-10 against 3.805 mm at 1e-8 (an FV fallback)
    cases = [rb.split_case("mu_i", "exact", "p1_dual", rtol) for rtol in (1e-8, 1e-10)]
    rows = run(cases)
    assert {row["discretization"] for row in rows} == {"p1_dual"}
    assert_agree_across_rtol(cases, rows, expected_groups=2)  # band width and band centre


def test_the_exact_heap_is_the_eps_to_zero_limit_of_the_regularised_one():
    cases = [rb.heap_case("heap_limit", "mu_i", route, "p1_dual", 22.6, 1e-10) for route in ("exact", "limit")]
    pairs = rb.limit_pairs(cases, run(cases))
    assert len(pairs) == 1 and pairs[0]["ok"], pairs
    assert pairs[0]["difference"] <= rb.TOL_LIMIT  # measured 2e-7 (docs/robustness.md): not the estimate's


def test_the_documented_refusals_exit_2_and_3():
    cases = rb.refused_cases(quick=False)
    rows = run(cases)
    assert sorted(row["exit"] for row in rows) == [2, 2, 2, 2, 3, 3, 3]
    for case, row in zip(cases, rows):
        if case.expect == 3:
            assert "critical angle" in row["message"], row["message"]
        else:  # one line naming the key
            assert "solver." in row["message"] and "\n" not in row["message"], row["message"]


def _fake(exit_code, value, est=math.nan):
    return {"exit": exit_code, "Q_star": value, "regularization_error": est}


def test_the_checks_flag_a_tolerance_disagreement_and_a_limit_mismatch():
    cases = [rb.heap_case("heap", "mu_i", "exact", "fv", 22.6, rtol) for rtol in (1e-6, 1e-8, 1e-10)]
    rows = [_fake(0, 1.0), _fake(0, 19.06), _fake(0, 19.06 * (1 + 2e-5))]
    (group,) = rb.tolerance_groups(cases, rows)  # rtol 1e-6 is not compared
    assert not group["ok"] and math.isclose(group["spread"], 2e-5 / (1 + 2e-5))
    rows[2] = _fake(4, 19.06)  # an unconverged run is check 1's failure, not compared
    assert rb.tolerance_groups(cases, rows) == []
    pair = [rb.heap_case("heap_limit", "mu_i", route, "fv", 22.6, 1e-10) for route in ("exact", "limit")]
    assert not rb.limit_pairs(pair, [_fake(0, 19.0), _fake(0, 19.01, 1e-4)])[0]["ok"]
    assert rb.limit_pairs(pair, [_fake(0, 19.0), _fake(0, 19.001, 1e-4)])[0]["ok"]
    assert rb.limit_pairs(pair, [_fake(0, 0.0), _fake(0, 1e-3, math.inf)])[0]["ok"]


@pytest.mark.slow
@pytest.mark.parametrize("family", list(rb.FAMILIES))
def test_the_whole_matrix(family):
    cases = rb.matrix(quick=False, only=(family,))
    rows = [rb.run_case(case, timeout=900) for case in cases]
    found = rb.checks(cases, rows)
    assert not found["outcome"], [(r["exit"], r["command"], r["message"]) for r in found["outcome"]]
    assert not found["tolerance_failures"], found["tolerance_failures"]
    assert not found["limit_failures"], found["limit_failures"]
