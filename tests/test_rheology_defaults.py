"""The defaults of the rheology interface (rheoflow.rheology.numerics): laws written with only what a
plugin must write get an accurate derivative and an exact inverse flow curve, pass the contract suite
and run in every scene; the contract suite refuses an analytic derivative or a closed-form inverse
that disagrees with the defaults.

The laws are registered as a fake plugin distribution
(:class:`rheoflow.testing.plugins.FakeDistributions`) for this module only."""
import math
import sys
import textwrap

import numpy as np
import pytest

import rheoflow
from rheoflow import registry
from rheoflow.testing.plugins import FakeDistributions
from rheoflow.rheology.base import Rheology
from rheoflow.rheology.regularization import Regularization
from rheoflow.schema import Material
from rheoflow.testing import RheologyContract

LAWS = textwrap.dedent('''
    """Laws written minimally: only Params, viscosity (or rate_viscosity) and yield_stress."""
    import numpy as np
    from pydantic import Field

    from rheoflow.rheology import Rheology, YieldStressLaw
    from rheoflow.schema import StrictModel


    class CarreauParams(StrictModel):
        eta_0: float = Field(10.0, gt=0, description="zero-shear viscosity [Pa s]")
        eta_inf: float = Field(1e-3, ge=0, description="infinite-shear viscosity [Pa s]")
        lam: float = Field(2.0, gt=0, description="time constant lambda [s]")
        n: float = Field(0.3, gt=0, le=1, description="power index [-]")


    class Carreau(Rheology):
        """Carreau fluid: eta = eta_inf + (eta_0 - eta_inf) (1 + (lambda |gd|)^2)^((n - 1)/2)."""

        Params = CarreauParams
        needs_regularization = False

        def viscosity(self, shear_rate, pressure):
            p = self.params
            x = p.lam * np.asarray(shear_rate, float)
            shape = np.broadcast(x, pressure).shape
            return np.broadcast_to(p.eta_inf + (p.eta_0 - p.eta_inf) * (1.0 + x * x) ** ((p.n - 1) / 2), shape)

        def yield_stress(self, pressure):
            return np.zeros(np.shape(pressure))


    def carreau_derivative(p, shear_rate):
        x = p.lam * np.asarray(shear_rate, float)
        return (p.eta_0 - p.eta_inf) * (p.n - 1) * p.lam * x * (1.0 + x * x) ** ((p.n - 3) / 2)


    class CarreauAnalytic(Carreau):
        """Carreau with its analytic derivative."""

        def viscosity_derivative(self, shear_rate, pressure):
            return carreau_derivative(self.params, shear_rate) * np.ones(np.shape(pressure))


    class CarreauBadDerivative(Carreau):
        """Carreau with an 'analytic' derivative 0.1 % off."""

        def viscosity_derivative(self, shear_rate, pressure):
            return 1.001 * carreau_derivative(self.params, shear_rate) * np.ones(np.shape(pressure))


    class CarreauBadInverse(Carreau):
        """Carreau with a 'closed-form' inverse 1e-6 off."""

        def shear_rate(self, stress, pressure):
            return (1 + 1e-6) * Rheology.shear_rate(self, stress, pressure)


    class MinimalHerschelBulkleyParams(StrictModel):
        yield_stress: float = Field(10.0, ge=0, description="yield stress tau_y [Pa]")
        consistency: float = Field(5.0, gt=0, description="consistency K [Pa s^n]")
        n: float = Field(0.5, gt=0, description="flow index n [-]")


    class MinimalHerschelBulkley(YieldStressLaw):
        """|tau| = tau_y + K |gd|^n above the yield stress; K r^(1-n), r the regularised 1/|gd|."""

        Params = MinimalHerschelBulkleyParams

        def yield_stress(self, pressure):
            return np.full(np.shape(pressure), self.params.yield_stress)

        def rate_viscosity(self, shear_rate, pressure):
            p = self.params
            return p.consistency * self.regularization.factor(shear_rate) ** (1 - p.n) * np.ones(np.shape(pressure))


    class MinimalMuIParams(StrictModel):
        mu_s: float = Field(0.38, gt=0, description="static friction [-]")
        mu_2: float = Field(0.64, gt=0, description="limiting friction [-]")
        I0: float = Field(0.279, gt=0, description="inertial-number constant [-]")


    class MinimalMuI(YieldStressLaw):
        """mu(I) of Jop, Forterre & Pouliquen (2006), written as yield and rate parts only."""

        Params = MinimalMuIParams

        def yield_stress(self, pressure):
            return self.params.mu_s * np.maximum(np.asarray(pressure, float), 0.0)

        def rate_viscosity(self, shear_rate, pressure):
            p, m = self.params, self.material
            pressure = np.maximum(np.asarray(pressure, float), 0.0)
            dsr = m.d * np.sqrt(m.rho_s)
            return (p.mu_2 - p.mu_s) * dsr * pressure / (p.I0 * np.sqrt(pressure) + dsr * np.abs(shear_rate) + 1e-150)

        def friction_limit(self):
            return self.params.mu_2


    class MinimalMuIUndeclared(MinimalMuI):
        """MinimalMuI that does not declare its friction limit."""

        def friction_limit(self):
            return float("inf")
''')
ENTRIES = {"carreau_minimal": "Carreau", "carreau_analytic": "CarreauAnalytic",
           "carreau_bad_derivative": "CarreauBadDerivative", "carreau_bad_inverse": "CarreauBadInverse",
           "herschel_bulkley_minimal": "MinimalHerschelBulkley", "mu_i_minimal": "MinimalMuI",
           "mu_i_minimal_undeclared": "MinimalMuIUndeclared"}
MODULE = "rf_default_laws"


@pytest.fixture(scope="module", autouse=True)
def minimal_laws(tmp_path_factory):
    fakes = FakeDistributions(tmp_path_factory.mktemp("plugin"))
    fakes.add("rf-default-laws", {"rheoflow.rheologies": {name: f"{MODULE}:{cls}" for name, cls in ENTRIES.items()}},
              {MODULE: LAWS})
    yield
    fakes.close()
    assert not set(ENTRIES) & set(registry.rheologies.names())


def law(name, kind="none", eps=0.0, **params):
    cls = registry.rheologies.get(name)
    return cls(cls.Params(**params), Material(), Regularization(kind, eps))


# -- the contract suite, as a plugin's tests would run it ----------------------------------------------

class TestCarreauContract(RheologyContract):
    name = "carreau_minimal"


class TestMinimalHerschelBulkleyContract(RheologyContract):
    name = "herschel_bulkley_minimal"


class TestMinimalMuIContract(RheologyContract):
    name = "mu_i_minimal"


def contract(name):
    return type(f"Contract_{name}", (RheologyContract,), {"name": name})()


def test_the_contract_checks_an_analytic_derivative_against_the_default():
    contract("carreau_analytic").test_derivative_matches_finite_differences()
    with pytest.raises(AssertionError, match="viscosity_derivative is off the finite differences"):
        contract("carreau_bad_derivative").test_derivative_matches_finite_differences()
    with pytest.raises(pytest.skip.Exception, match="uses the finite-difference derivative"):
        contract("carreau_minimal").test_derivative_matches_finite_differences()


def test_the_contract_checks_a_closed_form_inverse_against_the_default():
    with pytest.raises(AssertionError, match="Not equal to tolerance"):
        contract("carreau_bad_inverse").test_closed_form_inverse_matches_the_root_find()
    with pytest.raises(pytest.skip.Exception, match="uses the default inverse"):
        contract("carreau_minimal").test_closed_form_inverse_matches_the_root_find()


# -- the default derivative --------------------------------------------------------------------------

def carreau_derivative(p, gd):
    """d eta/d|gd| = (eta_0 - eta_inf) (n - 1) lambda^2 |gd| (1 + (lambda |gd|)^2)^((n - 3)/2)."""
    x = p.lam * gd
    return (p.eta_0 - p.eta_inf) * (p.n - 1) * p.lam * x * (1 + x * x) ** ((p.n - 3) / 2)


@pytest.mark.parametrize("params", [{}, {"eta_0": 100.0, "eta_inf": 0.0, "lam": 50.0, "n": 0.05},
                                    {"eta_0": 1.0, "eta_inf": 0.5, "lam": 1e-3, "n": 0.8}])
def test_default_derivative_is_the_analytic_carreau_derivative(params):
    carreau = law("carreau_minimal", **params)
    gd = np.geomspace(1e-6, 1e6, 97)[:, None]
    pressure = np.array([[1.0, 1e3]])
    exact = carreau_derivative(carreau.params, gd) * np.ones(pressure.shape)
    default = carreau.viscosity_derivative(gd, pressure)
    assert default.shape == exact.shape
    error = np.abs(default - exact)
    # 1e-8 relative where the derivative is not negligible next to eta/|gd| (lambda |gd| >= 1e-2);
    # below that, rounding of eta bounds the absolute error by about 1e-12 eta/|gd|
    sized = carreau.params.lam * gd[:, 0] >= 1e-2
    assert np.all(error[sized] <= 1e-8 * np.abs(exact[sized])), np.max(error[sized] / np.abs(exact[sized]))
    assert np.all(error <= 1e-12 * carreau.viscosity(gd, pressure) / gd)
    at_rest = carreau.viscosity_derivative(np.zeros(3), np.ones(3))  # one-sided: no negative rate
    assert np.all(np.abs(at_rest) <= 1e-10 * carreau.params.eta_0 * carreau.params.lam)


def test_the_default_derivative_never_evaluates_a_negative_rate():
    seen = []

    class Probe(registry.rheologies.get("carreau_minimal")):
        def viscosity(self, shear_rate, pressure):
            seen.append(np.min(shear_rate))
            return super().viscosity(shear_rate, pressure)

    probe = Probe(law("carreau_minimal").params, Material())
    probe.viscosity_derivative(np.array([0.0, 1e-300, 1e-14, 1e-12, 1.0, -2.0]), 1.0)
    assert seen and min(seen) >= 0.0


@pytest.mark.parametrize("kind", ["bercovier_engelman", "papanastasiou", "cap"])
@pytest.mark.parametrize("n", [0.4, 1.0, 1.6])
def test_default_rate_derivative_of_the_minimal_herschel_bulkley(kind, n):
    """d/d|gd| [K r^(1-n)] = K (1 - n) r^(-n) r'(|gd|), r the regularised 1/|gd|."""
    eps = 1e-2
    hb = law("herschel_bulkley_minimal", kind, eps, n=n)
    gd = np.geomspace(1e-6, 1e4, 81)
    gd = gd[np.abs(gd / eps - 1) > 0.05] if kind == "cap" else gd  # the cap's kink
    r, dr = hb.regularization.factor(gd), hb.regularization.factor_derivative(gd)
    exact = 5.0 * (1 - n) * r ** (-n) * dr
    scale = hb.rate_viscosity(gd, 1.0) / np.maximum(gd, eps)
    error = np.abs(hb.rate_viscosity_derivative(gd, 1.0) - exact)
    assert np.all(error <= 1e-8 * np.abs(exact) + 1e-12 * scale), np.max(error / scale)


# -- the default inverse flow curve ------------------------------------------------------------------

@pytest.mark.parametrize("params", [{}, {"eta_0": 100.0, "eta_inf": 0.0, "lam": 50.0, "n": 0.05},
                                    {"eta_0": 1.0, "eta_inf": 0.5, "lam": 1e-3, "n": 0.8}])
def test_default_inverse_round_trips_the_carreau_curve(params):
    carreau = law("carreau_minimal", **params)
    gd = np.geomspace(1e-9, 1e9, 181)[:, None]
    pressure = np.array([[1.0, 50.0]])
    stress = carreau.stress(gd, pressure)
    back = carreau.shear_rate(stress, pressure)
    np.testing.assert_allclose(back, gd * np.ones(pressure.shape), rtol=1e-10, atol=0)
    assert np.all(carreau.shear_rate(np.zeros(4), np.ones(4)) == 0)
    eta_0 = carreau.params.eta_0  # at the smallest stresses eta = eta_0: |gd| = tau/eta_0, or 0 below 1e-300 1/s
    assert float(carreau.shear_rate(1e-290 * eta_0, 1.0)) == pytest.approx(1e-290, rel=1e-10)
    assert float(carreau.shear_rate(1e-301 * eta_0, 1.0)) == 0.0
    assert float(carreau.shear_rate(stress[100, 0], 1.0)) == pytest.approx(gd[100, 0], rel=1e-10)  # scalars


@pytest.mark.parametrize("n", [0.4, 1.0, 1.6])
@pytest.mark.parametrize("tau_y", [0.0, 10.0])
def test_default_inverse_of_the_minimal_herschel_bulkley_is_the_closed_form(n, tau_y):
    """|gd| = ((|tau| - tau_y)/K)^(1/n) above the yield stress, 0 at and below it."""
    hb = law("herschel_bulkley_minimal", "bercovier_engelman", 1e-3, n=n, yield_stress=tau_y)
    excess = np.geomspace(1e-9, 1e6, 151)
    rate = hb.shear_rate(tau_y + excess, np.ones(excess.shape))
    np.testing.assert_allclose(rate, ((tau_y + excess - tau_y) / 5.0) ** (1 / n), rtol=1e-10, atol=0)
    below = hb.shear_rate(np.array([0.0, 0.5 * tau_y, tau_y]), np.ones(3))
    assert np.all(below == 0.0)


def mu_i_rate(mu, pressure, p, m):
    """|gd| = I0 (mu - mu_s)/(mu_2 - mu) sqrt(P/rho_s)/d (Jop et al. 2006, eq. 1 inverted)."""
    return p.I0 * (mu - p.mu_s) / (p.mu_2 - mu) * np.sqrt(pressure / m.rho_s) / m.d


@pytest.mark.parametrize("name", ["mu_i_minimal", "mu_i_minimal_undeclared"])
def test_default_inverse_of_a_minimal_mu_i_is_the_closed_form(name):
    """Also 0 at and below mu_s P, and inf at and beyond mu_2 P: through the declared friction limit, or
    (undeclared) because the bracket cannot be closed."""
    mu_i = law(name, "bercovier_engelman", 1e-3)
    p, m = mu_i.params, mu_i.material
    mu = p.mu_s + (p.mu_2 - p.mu_s) * np.linspace(1e-6, 1 - 1e-4, 101)[:, None]
    pressure = np.array([[1.0, 30.0, 1e3]])
    rate = mu_i.shear_rate(mu * pressure, pressure)
    np.testing.assert_allclose(rate, mu_i_rate(mu, pressure, p, m), rtol=1e-9, atol=0)
    builtin = registry.rheologies.get("mu_i")
    closed = builtin(builtin.Params(mu_s=p.mu_s, mu_2=p.mu_2, I0=p.I0), m).shear_rate(mu * pressure, pressure)
    np.testing.assert_allclose(rate, closed, rtol=1e-9, atol=0)  # the built-in closed form agrees
    for factor in (0.0, 0.5, 1.0):
        assert np.all(mu_i.shear_rate(factor * p.mu_s * pressure, pressure) == 0.0)
    # exactly at mu_2 P only a declared limit says inf: the rounded curve reaches it near |gd| = 1e28
    for factor in (1.0, 1.001, 2.0, 1e6) if name == "mu_i_minimal" else (1.001, 2.0, 1e6):
        assert np.all(mu_i.shear_rate(factor * p.mu_2 * pressure, pressure) == np.inf), factor
    assert mu_i.shear_rate(np.inf, 1.0) == np.inf


def test_a_stress_beyond_the_friction_limit_is_not_carried():
    """A law whose stress is bounded by a declared friction limit: inf at and beyond it, finite below."""
    mu_i = law("mu_i_minimal")
    tau = mu_i.params.mu_2 * np.array([1 - 1e-3, 1.0, 1 + 1e-12, 3.0])
    rate = mu_i.shear_rate(tau, 1.0)
    assert np.isfinite(rate[0]) and rate[0] > 0 and np.all(rate[1:] == np.inf)


def test_unregularised_is_a_copy_with_the_exact_flow_curve():
    hb = law("herschel_bulkley_minimal", "papanastasiou", 1.0)
    exact = hb.unregularised()
    assert exact is not hb and exact.regularization.kind == "none" and hb.regularization.kind == "papanastasiou"
    gd = np.array([1e-3, 1.0, 1e3])
    np.testing.assert_allclose(exact.stress(gd, 1.0), 10.0 + 5.0 * gd**0.5, rtol=1e-14)
    assert np.all(hb.stress(gd[:2], 1.0) < exact.stress(gd[:2], 1.0))  # the regularised curve lies below


# -- in a scene: the registry-driven simple-shear round trip that failed for such a law ----------------

@pytest.mark.parametrize("name", ["carreau_minimal", "herschel_bulkley_minimal"])
def test_simple_shear_round_trips_rate_to_stress_to_rate(name):
    def shear(**geometry):
        return rheoflow.run({"rheology": {"model": name},
                             "geometry": {"kind": "simple_shear", "gap": 0.01, "pressure": 100.0, **geometry}})

    rate_run = shear(wall_velocity=0.02)
    stress_run = shear(shear_stress=rate_run.diagnostics["shear_stress"])
    assert stress_run.diagnostics["shear_rate"] == pytest.approx(2.0, rel=1e-8)
    assert stress_run.diagnostics["wall_velocity"] == pytest.approx(0.02, rel=1e-8)


def test_base_class_defaults_need_no_scipy_at_import():
    """The root find imports scipy.optimize on use only (start-up time of the CLI)."""
    import subprocess

    code = ("import sys, rheoflow.rheology.base, rheoflow.rheology.mu_i, rheoflow.rheology.mu_i_regularized; "
            "print('scipy.optimize' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    assert math.isinf(Rheology.friction_limit(law("carreau_minimal")))
