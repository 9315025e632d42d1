"""The contract suite checks answers, not only form (issue 24), and a friction limit may depend on the
pressure.

Fixture plugins, installed as a fake distribution for this module
(:class:`rheoflow.testing.plugins.FakeDistributions`):

- ``chute_exact_off_by_two``: the incline whose declared exact profile is twice the true one (it passed
  the form-only suite: L2 error 0.50) must fail :class:`GeometryContract`'s order test; the incline
  itself passes it;
- ``runaway_chute``: a chute between sidewalls, u(y, z), written from scratch, that never compares its
  slope with the law's friction limit (half a degree beyond mu(I)'s it reports 66 m/s, converged) must
  fail the beyond-the-limit test; the same chute with :func:`rheoflow.geometry.base.check_slope`
  passes it;
- ``cohesive_mu_i``: ``|tau| = c + mu(I) P``, whose friction limit ``mu_2 + c/P`` depends on the
  pressure; it passes :class:`RheologyContract`, and the incline flows steadily above ``arctan(mu_2)``
  (the limit at its base pressure is higher) and refuses a slope above the limit at the base.
"""
import math
import textwrap

import numpy as np
import pytest

import rheoflow
from rheoflow import registry
from rheoflow.errors import NoSteadyFlowError
from rheoflow.schema import G, Material
from rheoflow.testing import GeometryContract, RheologyContract
from rheoflow.testing.plugins import FakeDistributions

SOURCE = textwrap.dedent('''
    """Fixture plugins of tests/test_contracts_check_answers.py."""
    import dataclasses
    import math

    import numpy as np
    from pydantic import Field

    from rheoflow.geometry.base import Axis, Boundary, Geometry, Problem, check_slope, steeper_than_the_limit
    from rheoflow.geometry.inclined_plane import InclinedPlane
    from rheoflow.rheology import YieldStressLaw
    from rheoflow.schema import G, StrictModel


    class ChuteOffByTwo(InclinedPlane):
        """The incline, with an exact profile twice the true one."""

        def layer_problem(self, rheology, cells, h):
            problem = super().layer_problem(rheology, cells, h)
            if problem.exact is None:
                return problem
            return dataclasses.replace(problem, exact=lambda x: 2.0 * problem.exact(x))


    class ChuteParams(StrictModel):
        theta_deg: float = Field(25.0, gt=0, lt=90, description="slope [deg]")
        width: float = Field(0.04, gt=0, description="channel width [m]")
        depth: float = Field(0.04, gt=0, description="layer depth [m]")


    class RunawayChute(Geometry):
        """A chute between rough sidewalls, u(y, z), that never compares its slope with the law's limit."""

        Params = ChuteParams
        default_cells = (16, 16)
        grid_dimensions = (2,)
        observable_units = {"surface_velocity": "m/s"}
        beyond_friction_limit = steeper_than_the_limit

        def problem(self, rheology, cells):
            p, rho = self.params, self.material.rho
            theta = math.radians(p.theta_deg)
            normal = rho * G * math.cos(theta)
            return Problem(axes=(Axis.uniform("y", p.width, cells[0]), Axis.uniform("z", p.depth, cells[1])),
                           boundaries={"y_min": Boundary.wall(), "y_max": Boundary.wall(),
                                       "z_min": Boundary.wall(), "z_max": Boundary.free()},
                           pressure=lambda x: normal * (p.depth - x["z"]), body_force=rho * G * math.sin(theta),
                           rheology=rheology, material=self.material)

        def observables(self, problem, fields):
            return {"surface_velocity": float(fields["u"][:, -1].max())}

        def diagnostics(self, problem, result):
            return {}, {}


    class GuardedChute(RunawayChute):
        """The same chute, refusing a slope at or above the law's friction limit."""

        def problem(self, rheology, cells):
            problem = super().problem(rheology, cells)
            check_slope(rheology, self.params.theta_deg, problem.pressure(problem.cell_coords()))
            return problem


    class CohesiveParams(StrictModel):
        mu_s: float = Field(0.38, gt=0, description="static friction [-]")
        mu_2: float = Field(0.64, gt=0, description="limiting friction at large I [-]")
        I0: float = Field(0.279, gt=0, description="inertial number scale [-]")
        cohesion: float = Field(20.0, ge=0, description="cohesion c [Pa]")


    class CohesiveMuI(YieldStressLaw):
        """Cohesive mu(I): |tau| = c + mu(I) P, so |tau|/P tends to mu_2 + c/P."""

        Params = CohesiveParams

        def yield_stress(self, pressure):
            p = self.params
            return p.cohesion + p.mu_s * np.maximum(np.asarray(pressure, float), 0.0)

        def rate_viscosity(self, shear_rate, pressure):
            p, m = self.params, self.material
            pressure = np.maximum(np.asarray(pressure, float), 0.0)
            dsr = m.d * np.sqrt(m.rho_s)
            return (p.mu_2 - p.mu_s) * dsr * pressure / (p.I0 * np.sqrt(pressure) + dsr * np.abs(shear_rate) + 1e-150)

        def friction_limit(self, pressure=None):
            p = self.params
            if pressure is None:
                return p.mu_2  # the infimum over pressures
            with np.errstate(divide="ignore"):
                return p.mu_2 + p.cohesion / np.asarray(pressure, float)
''')
ENTRIES = {"rheoflow.geometries": {"chute_exact_off_by_two": "rf_answer_fixtures:ChuteOffByTwo",
                                   "runaway_chute": "rf_answer_fixtures:RunawayChute",
                                   "guarded_chute": "rf_answer_fixtures:GuardedChute"},
           "rheoflow.rheologies": {"cohesive_mu_i": "rf_answer_fixtures:CohesiveMuI"}}


@pytest.fixture(scope="module", autouse=True)
def fixtures(tmp_path_factory):
    fakes = FakeDistributions(tmp_path_factory.mktemp("answer_fixtures"))
    fakes.add("rf-answer-fixtures", ENTRIES, {"rf_answer_fixtures": SOURCE})
    yield
    fakes.close()


def contract(name: str) -> GeometryContract:
    return type(f"Contract_{name}", (GeometryContract,), {"name": name})()


# -- an exact profile that is not the answer fails ----------------------------------------------------

def test_an_exact_profile_off_by_two_fails_the_contract():
    with pytest.raises(AssertionError, match=r"does not converge to the declared exact profile.*observed order"):
        contract("chute_exact_off_by_two").test_exact_profile_converges_at_its_order()


def test_the_true_exact_profile_passes_the_contract():
    contract("inclined_plane").test_exact_profile_converges_at_its_order()


# -- success past the friction limit fails ------------------------------------------------------------

def test_a_chute_that_succeeds_past_its_friction_limit_fails_the_contract():
    # on FV, whose discrete chute has a steady answer half a degree past the limit (66 m/s); on P1 (the
    # default for mu(I) on this uniform grid) the iterate grows without bound and the run ends
    # unconverged, which the contract accepts
    class OnFV(GeometryContract):
        name = "runaway_chute"

        def _config(self, *args, **kw):
            cfg = super()._config(*args, **kw)
            cfg["solver"]["discretization"] = "fv"
            return cfg

    with pytest.raises(AssertionError, match=r"reported a converged steady answer"):
        OnFV().test_refuses_a_state_beyond_the_friction_limit()


def test_the_chute_that_refuses_past_its_friction_limit_passes_the_contract():
    chute = contract("guarded_chute")
    chute.test_refuses_a_state_beyond_the_friction_limit()
    chute.test_smoke_run_with_the_null_model(None)  # below the limit it runs
    with pytest.raises(NoSteadyFlowError, match=r"critical angle arctan\(0\.64347\) = 32\.7600 deg of mu_i; "):
        rheoflow.run({"rheology": {"model": "mu_i"}, "geometry": {"kind": "guarded_chute", "theta_deg": 33.0}})


def test_a_scene_without_a_stress_or_a_slope_is_skipped_saying_so():
    with pytest.raises(pytest.skip.Exception, match="cavity declares no state beyond a friction limit"):
        contract("cavity").test_refuses_a_state_beyond_the_friction_limit()


# -- a friction limit that depends on the pressure ---------------------------------------------------

class TestCohesiveLawContract(RheologyContract):
    name = "cohesive_mu_i"

    @pytest.mark.parametrize("geometry", ["inclined_plane", "simple_shear", "annular_shear"])
    def test_smoke_run_on_every_geometry(self, geometry, tmp_path):  # the three of a pressure-dependent limit
        super().test_smoke_run_on_every_geometry(geometry, tmp_path)


def cohesive(**params):
    cls = registry.rheologies.get("cohesive_mu_i")
    return cls(cls.Params(**params), Material())


def base_pressure(theta_deg: float, depth: float = 0.01) -> float:
    return Material().rho * G * math.cos(math.radians(theta_deg)) * depth


def test_the_limit_depends_on_the_pressure_and_bounds_the_inverse():
    law = cohesive()
    p = np.array([10.0, 100.0, 1000.0])
    np.testing.assert_allclose(law.friction_limit(p), 0.64 + 20.0 / p, rtol=1e-15)
    assert law.friction_limit() == 0.64  # no pressure: the bound that holds at every depth
    assert np.all(law.shear_rate(law.friction_limit(p) * p, p) == np.inf)
    assert np.all(np.isfinite(law.shear_rate(0.999 * law.friction_limit(p) * p, p)))
    # above mu_2 P but below the limit at that pressure a finite rate carries the stress
    rate = law.shear_rate(0.7 * 100.0, 100.0)
    assert np.isfinite(rate) and rate > 0


def test_the_incline_flows_above_arctan_mu2_where_the_base_pressure_allows():
    theta = 35.0  # tan = 0.700 > mu_2 = 0.64; the limit at the base, 0.64 + 20/120.5 = 0.806, is above it
    assert 0.64 < math.tan(math.radians(theta)) < float(cohesive().friction_limit(base_pressure(theta)))
    result = rheoflow.run({"rheology": {"model": "cohesive_mu_i"},
                           "geometry": {"kind": "inclined_plane", "theta_deg": theta},
                           "solver": {"cells": 64}})
    assert result.converged and result.diagnostics["surface_velocity"] > 0
    assert result.diagnostics["l2_error"] < 2e-2  # against the exact profile of the law's flow curve


def test_the_incline_refuses_a_slope_above_the_limit_at_its_base():
    theta = 40.0  # tan = 0.839 > 0.64 + 20/112.7 = 0.817 at the base; a shallower depth would still flow
    limit = float(cohesive().friction_limit(base_pressure(theta)))
    assert limit < math.tan(math.radians(theta))
    with pytest.raises(NoSteadyFlowError) as err:
        rheoflow.run({"rheology": {"model": "cohesive_mu_i"},
                      "geometry": {"kind": "inclined_plane", "theta_deg": theta}, "solver": {"cells": 64}})
    message = str(err.value)
    assert f"arctan({limit:.5g})" in message and "at the pressure 112.7 Pa of the layer" in message, message
    shallow = rheoflow.run({"rheology": {"model": "cohesive_mu_i"},
                            "geometry": {"kind": "inclined_plane", "theta_deg": theta, "depth": 0.005},
                            "solver": {"cells": 64}})
    assert shallow.converged


def test_a_law_with_the_one_number_interface_keeps_working():
    """``friction_limit(self)`` of a law written before the pressure argument: its number, everywhere."""
    from rheoflow.rheology.base import YieldStressLaw

    class Legacy(YieldStressLaw):
        """A law stating its limit as one number."""
        Params = registry.rheologies.get("cohesive_mu_i").Params
        yield_stress = registry.rheologies.get("cohesive_mu_i").yield_stress
        rate_viscosity = registry.rheologies.get("cohesive_mu_i").rate_viscosity

        def friction_limit(self):
            return 0.7

    law = Legacy(Legacy.Params(), Material())
    assert law.friction_limit() == 0.7
    np.testing.assert_array_equal(law.friction_limit(np.array([1.0, 2.0])), [0.7, 0.7])
    assert law.shear_rate(0.7 * 100.0, 100.0) == np.inf and np.isfinite(law.shear_rate(0.69 * 100.0, 100.0))
