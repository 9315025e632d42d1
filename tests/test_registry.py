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


def test_interface_check_of_a_registry_without_a_base():
    from pydantic import BaseModel

    class Params(BaseModel):
        pass

    class Anything:
        pass

    reg = registry.Registry("widget", "rheoflow.no_such_group")
    assert reg.names() == [] and reg.entries() == []
    assert reg.interface_problem(type("WithParams", (), {"Params": Params})) is None
    assert reg.interface_problem(Anything) == "Anything has no Params (the pydantic model of its parameters)"
    assert reg.interface_problem(len) == "it is a builtin_function_or_method, not a class"
    with pytest.raises(PluginError, match=r"unknown widget 'x' \(known: none\)"):
        reg.get("x")


def test_builtin_classes_pass_and_others_fail_the_kind_check():
    from rheoflow.rheology.newtonian import Newtonian

    assert registry.rheologies.interface_problem(Newtonian) is None
    assert registry.geometries.interface_problem(Newtonian) == \
        "Newtonian does not subclass rheoflow.geometry.base.Geometry"
