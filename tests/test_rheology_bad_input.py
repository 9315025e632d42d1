"""Bad rheology parameters: exit code 2, one line naming the key, the value and why; nothing written."""
import pytest
import yaml

CASES = [
    ("bingham", "yield_stress", -1.0, "greater than or equal to 0"),
    ("bingham", "plastic_viscosity", 0.0, "greater than 0"),
    ("drucker_prager", "viscosity", -2.0, "greater than 0"),
    ("drucker_prager", "cohesion", -1.0, "greater than or equal to 0"),
    ("mu_i_regularized", "alpha", 2.0, "less than 2"),
    ("mu_i_regularized", "alpha", 3.5, "less than 2"),
    ("mu_i_regularized", "mu_inf", -0.1, "greater than or equal to 0"),
    ("herschel_bulkley", "n", 0.0, "greater than 0"),
    ("herschel_bulkley", "n", -0.5, "greater than 0"),
    ("newtonian", "viscosity", -1.0, "greater than 0"),
]


@pytest.mark.parametrize("model, key, value, why", CASES)
def test_rejected_with_one_line(model, key, value, why, cli, tmp_path):
    config = tmp_path / "bad.yaml"
    config.write_text(yaml.safe_dump({"rheology": {"model": model, key: value}}))
    out = tmp_path / "bad.h5"
    code, stdout, stderr = cli("run", config, "-o", out)
    assert code == 2
    assert stderr.strip() == f"rheoflow: error: rheology.{key}: Input should be {why} (got {value!r})"
    assert not out.exists() and not list(tmp_path.glob("*.h5"))


def test_mu_2_below_mu_s_is_refused(cli):
    code, _, stderr = cli("validate", "--set", "rheology.model=mu_i_regularized", "--set", "rheology.mu_2=0.3")
    assert code == 2 and "mu_2 (0.3) must exceed mu_s" in stderr and len(stderr.strip().splitlines()) == 1
