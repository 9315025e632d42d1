"""Plugin failures: a broken entry point names itself and spoils nothing else; two packages that
register one name are refused, nothing silently shadowed. The fake distributions are a
``*.dist-info`` folder (METADATA, entry_points.txt) and a module on a temporary sys.path entry."""

import pytest

from rheoflow import registry
from rheoflow.config import validate
from rheoflow.errors import ConfigError, PluginError
from rheoflow.testing.plugins import FakeDistributions


@pytest.fixture
def install(tmp_path):
    """``install(dist, entries, modules)`` puts a fake distribution on sys.path; all undone afterwards."""
    fakes = FakeDistributions(tmp_path)
    yield lambda dist, entries, modules: fakes.add(dist, {"rheoflow.rheologies": entries}, modules)
    fakes.close()
    assert not {"broken_law", "extra_law"} & set(registry.rheologies.names())


def test_a_plugin_that_fails_to_import_names_itself(install, cli):
    install("rf-broken-plugin", {"broken_law": "rf_broken_mod:Law"},
            {"rf_broken_mod": "raise ImportError('needs the package not_installed_xyz')\n"})
    install("rf-good-plugin", {"extra_law": "rf_good_mod:Extra"},
            {"rf_good_mod": "from rheoflow.rheology.newtonian import Newtonian\n\n"
                            "class Extra(Newtonian):\n    '''A Newtonian copy from another package.'''\n"})
    assert {"broken_law", "extra_law", "bingham"} <= set(registry.rheologies.names())
    with pytest.raises(PluginError) as err:
        registry.rheologies.get("broken_law")
    assert str(err.value) == ("rheology 'broken_law' from package 'rf-broken-plugin' failed to load "
                              "(rf_broken_mod:Law): ImportError: needs the package not_installed_xyz")
    # the others still load, from rheoflow and from the other plugin
    assert registry.rheologies.get("bingham").__name__ == "Bingham"
    assert registry.rheologies.get("extra_law").__name__ == "Extra"
    code, out, _ = cli("list")
    assert code == 0
    broken = [line for line in out.splitlines() if line.split()[:1] == ["broken_law"]]
    assert len(broken) == 1 and "rf-broken-plugin" in broken[0] and "FAILED TO LOAD" in broken[0]
    assert any(line.split()[:2] == ["extra_law", "rf-good-plugin"] for line in out.splitlines())
    code, _, stderr = cli("validate", "--set", "rheology.model=broken_law")
    assert code == 2 and stderr.count("\n") == 1
    assert stderr.startswith("rheoflow: error: rheology.model: rheology 'broken_law' from package 'rf-broken-plugin'")


def test_two_packages_registering_one_name_are_refused(install, cli):
    install("rf-dup-plugin", {"bingham": "rf_dup_mod:Bingham"},
            {"rf_dup_mod": "from rheoflow.rheology.bingham import Bingham\n"})
    assert registry.rheologies.names().count("bingham") == 1
    with pytest.raises(PluginError) as err:
        registry.rheologies.get("bingham")
    message = str(err.value)
    assert message.startswith("rheology 'bingham' is registered by more than one package:")
    assert "rheoflow (rheoflow.rheology.bingham:Bingham)" in message and "rf-dup-plugin (rf_dup_mod:Bingham)" in message
    with pytest.raises(ConfigError, match=r"^rheology\.model: rheology 'bingham' is registered by more than one"):
        validate({"rheology": {"model": "bingham"}})
    assert registry.rheologies.get("mu_i").__name__ == "MuI"  # other names are unaffected
    code, _, stderr = cli("run", "--set", "rheology.model=bingham")
    assert code == 2 and "uninstall one of them" in stderr
