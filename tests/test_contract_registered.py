"""The contract suite over every registered component (registry-driven: a new registration is tested
for free). Plugins subclass the same bases in their own tests (docs/plugins.md)."""
from rheoflow import registry
from rheoflow.testing import GeometryContract, RheologyContract, SolverContract


def _contract_classes(base, names):
    return {f"Test{base.__name__}_{name}": type(f"Test{base.__name__}_{name}", (base,), {"name": name})
            for name in names}


globals().update(_contract_classes(RheologyContract, registry.rheologies.names()))
globals().update(_contract_classes(GeometryContract, registry.geometries.names()))
globals().update(_contract_classes(SolverContract, registry.solvers.names()))
