"""The configuration reference is generated from the parameter models; it must be current."""
from rheoflow import docgen, registry


def test_configuration_reference_is_up_to_date():
    assert docgen.main(["--check"]) == 0, "run: python -m rheoflow.docgen"


def test_reference_lists_every_key_of_every_builtin_component():
    text = docgen.TARGET.read_text()
    for section, reg in (("rheology", registry.rheologies), ("geometry", registry.geometries),
                         ("solver", registry.solvers)):
        for entry in reg.entries():
            if entry.package == "rheoflow":
                for key in reg.get(entry.name).Params.model_fields:
                    assert f"`{section}.{key}`" in text, (entry.name, key)
