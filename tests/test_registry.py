"""Registries: entry-point discovery, unknown names with the closest match."""
import pytest

from rheoflow import registry
from rheoflow.errors import PluginError


def test_builtins_come_from_entry_points():
    assert {"mu_i", "newtonian"} <= set(registry.rheologies.names())
    assert "inclined_plane" in registry.geometries.names()
    assert "fipy" in registry.solvers.names()
    assert all(e.package == "rheoflow" for e in registry.rheologies.entries() if e.name in ("mu_i", "newtonian"))


def test_unknown_name_lists_known_and_closest():
    with pytest.raises(PluginError) as err:
        registry.rheologies.get("newtonain")
    message = str(err.value)
    assert "unknown rheology 'newtonain'" in message and "mu_i" in message and "did you mean 'newtonian'" in message


def test_component_knows_its_registered_name():
    assert registry.rheologies.get("mu_i").registered_name == "mu_i"
