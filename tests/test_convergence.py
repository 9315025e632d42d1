"""Honest convergence (docs/numerics.md, "When a level has converged"): a level of the continuation is
converged where its residual, relative to the driving forces, is below its tolerance, or where it stalls
beneath the round-off floor on a settled answer; a blown-up iterate, which lies beneath its own floor,
never is. A plugin law whose stress saturates below the weight of a steep layer (and that declares no
friction limit, so nothing refuses the scene up front) has no steady flow: its runs end unconverged with
a line saying why, exit 4. The rule itself (:class:`rheoflow.solvers.continuation.Verdict`) is tested on
made-up residual sequences."""
import math

import numpy as np
import pytest

import rheoflow
from rheoflow import registry
from rheoflow.solvers.continuation import FAILED_SEARCHES, GROWTH, SETTLED, Record, Verdict
from rheoflow.testing.plugins import FakeDistributions

SATURATING = '''
import numpy as np
from pydantic import Field
from rheoflow.rheology.base import Rheology
from rheoflow.schema import StrictModel


class Params(StrictModel):
    max_stress: float = Field(10.0, gt=0, description="the stress it saturates at [Pa]")
    rate: float = Field(1.0, gt=0, description="the shear rate of saturation [1/s]")


class Saturating(Rheology):
    """|tau| = max_stress tanh(|gd| / rate): a stress that never exceeds max_stress."""

    Params = Params
    needs_regularization = False

    def viscosity(self, shear_rate, pressure):
        x = np.abs(np.asarray(shear_rate, float)) / self.params.rate * np.ones(np.shape(pressure))
        small = x < 1e-8
        return self.params.max_stress / self.params.rate * np.where(small, 1.0, np.tanh(x) / np.where(small, 1.0, x))

    def yield_stress(self, pressure):
        return np.zeros(np.shape(pressure))
'''
INCLINE = "configs/inclined_plane/bagnold_glass_25deg.yaml"
HEAP = "configs/heap/jop2006_fig3.yaml"
# the 1 cm layer at 25 deg needs 62 Pa at its base; the law carries 10 Pa at most
LAW = "rheology={model: saturating_test, max_stress: 10.0}"
REASONS = ("the iterate grows without bound", "the line search found no step that reduces the residual")


@pytest.fixture
def saturating(tmp_path):
    fakes = FakeDistributions(tmp_path)
    fakes.add("rf-saturating", {"rheoflow.rheologies": {"saturating_test": "rf_saturating_mod:Saturating"}},
              {"rf_saturating_mod": SATURATING})
    yield "saturating_test"
    fakes.close()
    assert "saturating_test" not in registry.rheologies.names()


def test_a_law_that_cannot_carry_the_layer_is_not_converged_and_exits_4(saturating, cli, tmp_path):
    out = tmp_path / "chute.h5"
    code, stdout, stderr = cli("run", INCLINE, "--set", LAW, "-o", out)
    assert code == 4
    assert stderr.count("\n") == 1 and stderr.startswith("rheoflow: error: the iterate grows without bound")
    assert "no steady solution" in stderr and "converged         False" in stdout
    result = rheoflow.load(out)  # written, but as what it is
    assert result.converged is False and result.attrs["message"].startswith("the iterate grows without bound")
    assert result.iterations < 10  # stopped at once, not after the iteration budget


def test_the_same_law_at_a_gentle_slope_converges(saturating):
    # 5 deg with 100 Pa: the stress the layer needs (15 Pa at the base) is carried
    result = rheoflow.run(INCLINE, overrides=[LAW, "geometry.theta_deg=5", "rheology.max_stress=100"])
    assert result.converged and result.residual <= result.attrs["rtol"]
    assert np.all(np.isfinite(result.u)) and result.u.max() > 0


@pytest.mark.parametrize("settings, prefix", [
    (["solver.cells=[36,40]"], ""),
    (["solver.cells=[72,80]", "solver.sequencing=true"], "grid 18x20: "),  # the sequence's coarsest grid
])
def test_a_heap_of_the_saturating_law_is_not_converged_directly_or_by_grid_sequencing(saturating, settings, prefix):
    result = rheoflow.run(HEAP, overrides=[LAW, "geometry.depth=0.05", *settings])
    assert not result.converged
    assert result.attrs["message"].startswith(tuple(prefix + reason for reason in REASONS))


# -- the rule on made-up sequences --------------------------------------------------------------------

class FixedFloor:
    """A system whose round-off floor is a fixed number (the driving forces are 1)."""

    def __init__(self, floor):
        self.floor = floor

    def residual_floor(self, x, law):
        return self.floor


def judge(floor, residuals, iterates, searched=None, start=None):
    """Feed ``residuals`` (the first is the level's start) and ``iterates`` to a fresh Verdict; returns the
    last answer, the verdict and the record."""
    rec = Record()
    verdict = Verdict(rec, FixedFloor(floor), None, 1.0, 1e-12, "Newton iterations", 0.5,
                      np.asarray(iterates[0], float), residuals[0])
    searched = searched or [False] * len(residuals)
    answer = None
    for x_before, x, r, s in zip(iterates, iterates[1:], residuals[1:], searched[1:]):
        rec.iterations += 1
        answer = verdict.after(np.asarray(x, float), np.asarray(x_before, float), r, s)
        if answer is not None:
            break
    return answer, verdict, rec


PLUG = [1.0, 2.0, 2.0 + 1e-13]  # a settled answer: the last step moved it by 5e-14 of its norm


def test_a_settled_stall_beneath_the_floor_is_converged_and_says_so():
    answer, _, rec = judge(1e-6, [1.0, 3e-7, 2.9e-7], PLUG)
    assert answer is True and rec.floor_limited and rec.floor == 1e-6


def test_a_residual_still_halving_beneath_the_floor_goes_on():
    answer, _, rec = judge(1e-6, [1.0, 3e-7, 1.4e-7], PLUG)
    assert answer is None and not rec.floor_limited


def test_an_iterate_that_still_moves_is_not_excused_by_the_floor():
    moving = [1.0, 2.0, 2.0 * (1 + 2 * SETTLED)]
    answer, _, rec = judge(1e-6, [1.0, 3e-7, 2.9e-7], moving)
    assert answer is None and not rec.floor_limited


class GrowingFloor:
    """A system whose round-off floor grows with |x| (1e-3 |x|, as a moving plug's does)."""

    def residual_floor(self, x, law):
        return 1e-3 * float(np.linalg.norm(x))


def test_a_residual_above_the_level_start_is_not_excused_by_the_floor():
    # beneath the floor of the iterate (a blown-up iterate's: 25) but above where the level began, at rest
    rec = Record()
    verdict = Verdict(rec, GrowingFloor(), None, 1.0, 1e-12, "Newton iterations", 0.5, np.zeros(1), 1.0)
    assert verdict.after(np.array([2.5e4]), np.array([2.5e4 * (1 - 1e-12)]), 6.0, False) is None
    assert verdict.after(np.array([2.5e4]), np.array([2.5e4 * (1 - 1e-12)]), 5.9, False) is None
    assert not rec.floor_limited and rec.floor == 25.0


def test_a_level_that_starts_beneath_its_floor_may_stall_above_its_start():
    # a multiplier update from a settled answer: the start is round-off already, so is what follows
    answer, _, rec = judge(1e-6, [4.0e-8, 1e-7, 9e-8], PLUG)
    assert answer is True and rec.floor_limited


def test_a_residual_that_rose_twice_is_not_excused_by_the_floor():
    # the second step still moves the iterate (not excused), the third is settled but the residual rose twice
    # to more than twice where it was
    answer, _, rec = judge(1e-6, [1.0, 1e-7, 1.5e-7, 2.1e-7], [1.0, 2.0, 2.5, 2.5 + 1e-13])
    assert answer is None and not rec.floor_limited


def test_round_off_scatter_beneath_the_floor_is_not_a_rising_residual():
    answer, _, rec = judge(1e-6, [1.0, 1e-7, 1.5e-7, 1.9e-7], [1.0, 2.0, 2.5, 2.5 + 1e-13])
    assert answer is True and rec.floor_limited


def test_a_failed_line_search_is_not_excused_and_two_in_a_row_end_the_level():
    answer, verdict, rec = judge(1e-6, [1.0, 3e-7, 2.9e-7], PLUG, searched=[False, False, True])
    assert answer is None and not rec.floor_limited  # one is passed: the next step may decrease
    failing = [1.0, 0.9, 0.9, 0.9]
    answer, verdict, rec = judge(1e-9, failing, [1.0, 2.0, 2.0, 2.0], searched=[False, True, True, True])
    assert answer is False and FAILED_SEARCHES == 2 and rec.iterations == 2
    assert verdict.message == ("the line search found no step that reduces the residual (9.00e-01) at 2 "
                               "successive Newton iterations")


def test_an_iterate_growing_while_the_residual_does_not_fall_ends_the_level():
    norms = [1.0, GROWTH, GROWTH**2, GROWTH**3]
    answer, verdict, rec = judge(0.0, [1.0, 1.0, 1.5, 2.0], [[n] for n in norms])
    assert answer is False and rec.iterations == 3
    assert verdict.message.startswith("the iterate grows without bound (its norm 1.00e+00 -> 1.00e+03 over the "
                                      "last 3 Newton iterations")


def test_an_iterate_growing_while_the_residual_fluctuates_upwards_ends_the_level():
    # the saturating law's blow-up: 0.89 -> 0.91 -> 8.0 -> 7.0 times the driving forces
    norms = [0.32, 3.2e3, 3.5e8, 5.4e20]
    answer, verdict, _ = judge(0.0, [0.89, 0.91, 8.0, 7.0], [[n] for n in norms])
    assert answer is False and verdict.message.startswith("the iterate grows without bound")


def test_an_iterate_growing_while_the_residual_falls_goes_on():
    norms = [1.0, GROWTH, GROWTH**2, GROWTH**3]
    answer, _, _ = judge(0.0, [1.0, 1.0, 0.5, 0.6], [[n] for n in norms])
    assert answer is None


# -- the round-off floor is still what it was made for ------------------------------------------------

@pytest.mark.parametrize("cells", [200, 2000])
def test_a_moving_plug_still_converges_to_its_round_off_floor(cells):
    # a Bingham film: the plug's regularised viscosity tau_y/eps multiplies the rounding error of every
    # velocity difference, so the residual cannot reach rtol (floor 3e-7 at 200 cells, 3e-5 at 2000)
    result = rheoflow.run({"rheology": {"model": "bingham", "yield_stress": 10.0, "plastic_viscosity": 1.0},
                           "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": 0.01},
                           "solver": {"cells": cells, "rtol": 1e-10}})
    assert result.converged and result.attrs["residual_floor"] > result.attrs["rtol"]
    assert result.attrs["message"] == "converged to the round-off floor of the residual, above rtol"
    assert result.residual <= result.attrs["residual_floor"]
    assert result.diagnostics["l2_error"] < 1e-4 and math.isfinite(result.diagnostics["flow_rate"])


def test_the_exact_route_still_stops_on_settled_levels_whose_floor_is_near_the_driving_forces():
    # 1-D exact Bingham film at 800 cells: the path following's last levels (eps down to 1e-15 sqrt(g/d))
    # stall beneath floors of the order of the forces on settled iterates; a bound on the floor ended them
    rho, g, theta, h, tau_y = 0.6 * 2500.0, 9.81, math.radians(25.0), 0.01, 20.0
    f = rho * g * math.sin(theta)
    result = rheoflow.run({"rheology": {"model": "bingham", "yield_stress": tau_y, "plastic_viscosity": 1.0,
                                        "regularization": {"kind": "none"}},
                           "geometry": {"kind": "inclined_plane", "theta_deg": 25.0, "depth": h},
                           "solver": {"cells": 800}})
    assert result.converged and result.attrs["exact_method"] == "multipliers"
    assert result.attrs["residual_floor"] > 0.1
    z = result.mesh["z"]
    zc = np.minimum(z, h - tau_y / f)
    film = f / 2 * (2 * (h - tau_y / f) * zc - zc**2)  # parabola below the plug, rigid plug above
    # second order: 2.6e-5 at 160 cells (test_exact_yield.py), so about 1e-6 at 800
    assert np.linalg.norm(result.u - film) / np.linalg.norm(film) < 2e-6


def test_an_iterate_growing_from_next_to_nothing_closer_to_equilibrium_than_rest_goes_on():
    # the P1 exact heap at 20.95 deg, 72 x 80, on its first penalty level: 3.7e-9 -> 3.7e-4 m/s while the
    # relative residual rose 1.5e-3 -> 3.6e-2, still far below rest's 1: it converged (Q* = 0.0026)
    norms = [3.72e-9, 3.7e-8, 3.7e-6, 3.70e-4]
    answer, _, _ = judge(0.0, [1.53e-3, 2e-3, 1e-2, 3.58e-2], [[n] for n in norms])
    assert answer is None
