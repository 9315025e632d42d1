"""The layering of docs/architecture.md ("Who may import whom"), read from the source with ``ast``: every
``import`` of a rheoflow module, at the top of a file or inside a function, is an edge of one graph, and

- the graph has no cycle (a function-level import that closes a circle is still a circle: it hides the
  cycle from the import system, not from the design);
- no law (``rheoflow/rheology/``), no scene (``rheoflow/geometry/``) and not ``problem.py`` imports a
  solver or FiPy: a law declares its fields' equations solver-free (``rheoflow.rheology.fields``) and the
  solvers discretise them.
"""
import ast
import functools
from pathlib import Path

import numpy as np
import pytest

import rheoflow

ROOT = Path(rheoflow.__file__).parent


@functools.cache
def _modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the package (a package is its ``__init__``)."""
    names = {}
    for path in ROOT.rglob("*.py"):
        parts = ("rheoflow",) + path.relative_to(ROOT).with_suffix("").parts
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return names


def _imported(path: Path, name: str, modules) -> set[str]:
    """The rheoflow modules ``name`` (at ``path``) imports, anywhere in its body; ``from X import Y`` is
    module ``X.Y`` where that is a module, else ``X``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([node.module] if node.module else []))
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                       for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in modules:  # a name inside a module: the module
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


@functools.cache
def import_graph() -> dict[str, frozenset[str]]:
    modules = _modules()
    return {name: frozenset(_imported(path, name, modules)) for name, path in modules.items()}


def _cycles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    out.append(sorted(component))
    return out


def test_the_cycle_finder_finds_a_circle_and_passes_a_tree():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == []


def test_the_graph_sees_function_level_and_relative_imports():
    graph = import_graph()
    assert "rheoflow.solvers.elimination" in graph["rheoflow.solvers.newton"]  # inside Newton.eliminate
    assert "rheoflow.result" in graph["rheoflow.study.results"]  # relative, two levels up
    assert "rheoflow.rheology.fields" in graph["rheoflow.rheology.nonlocal_fluidity"]


def test_no_import_cycle_among_rheoflow_modules():
    graph = import_graph()
    cycles = _cycles(graph)
    shown = ["; ".join(f"{m} -> {sorted(graph[m] & set(c))}" for m in c) for c in cycles]
    assert not cycles, "import cycles: " + " | ".join(shown)


@pytest.mark.parametrize("layer", ["rheoflow.rheology", "rheoflow.geometry", "rheoflow.problem"])
def test_laws_scenes_and_problems_import_no_solver(layer):
    graph = import_graph()
    offenders = {name: sorted(t for t in targets if t.startswith("rheoflow.solvers"))
                 for name, targets in graph.items() if name == layer or name.startswith(layer + ".")}
    assert not {k: v for k, v in offenders.items() if v}
    for name in offenders:
        text = _modules()[name].read_text()
        assert "import fipy" not in text and "from fipy" not in text, name


# -- a law declares its field; the solvers discretise it ----------------------------------------------

def _ngf_problem(**law):
    from rheoflow.config import load_config

    cfg = load_config({"rheology": {"model": "nonlocal_fluidity", **law},
                       "geometry": {"kind": "inclined_plane", "theta_deg": 25.0}, "solver": {"cells": 20}})
    scene = cfg.geometry.cls(cfg.geometry.params, cfg.material)
    return scene.problem(cfg.build_rheology(), (20,)), cfg


@pytest.mark.parametrize("wall, base", [("zero", "dirichlet"), ("no_flux", "neumann")])
def test_the_nonlocal_law_declares_its_fluidity_without_a_solver_object(wall, base):
    from rheoflow.rheology.fields import FluidityField

    problem, _ = _ngf_problem(wall_fluidity=wall)
    (field,) = problem.equations
    assert type(field) is FluidityField and not type(field).__module__.startswith("rheoflow.solvers")
    assert field.spec.boundaries["z_min"].kind == base and field.spec.boundaries["z_max"].kind == "neumann"
    law = problem.rheology
    assert field.length == law.params.A * law.material.d and field.mu_s == law.params.mu_s and field.spec.positive
    mu, P = np.array([0.3, 0.6]), np.array([50.0, 50.0])
    assert np.array_equal(field.local(mu, P), law.local_fluidity(mu, P))
    assert problem.fields[1] is field.spec


def test_the_solvers_discretise_a_declaration_and_refuse_an_unknown_kind():
    from rheoflow.solvers.fluidity import FluidityEquation
    from rheoflow.solvers.system import System, discretised

    problem, _ = _ngf_problem()
    system = System(problem)
    (eq,) = system.equations
    assert isinstance(eq, FluidityEquation) and eq.field is problem.equations[0] and eq.spec is eq.field.spec
    assert discretised(eq, problem) is eq  # a discretised equation (a plugin's own) is taken as given
    with pytest.raises(TypeError, match="kind str, which no discretisation of rheoflow.solvers builds"):
        discretised("fluidity", problem)


# -- drivers call declared interfaces -----------------------------------------------------------------

def test_drivers_and_scenes_probe_no_object_for_an_attribute():
    for layer in ("drivers", "geometry"):
        for path in (ROOT / layer).glob("*.py"):
            calls = [n.func.id for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Call)
                     and isinstance(n.func, ast.Name) and n.func.id in ("hasattr", "getattr")]
            # the scenes' Params validators read their own fields by name: getattr(self, key), no probe
            allowed = {"getattr"} if layer == "geometry" else set()
            assert set(calls) <= allowed, f"{path.name}: {calls}"


def test_the_solver_interface_defaults_that_drivers_rely_on():
    from pydantic import BaseModel

    from rheoflow.solvers.base import Solver

    class Plain(BaseModel):
        rtol: float = 1e-8

    class Opted(BaseModel):
        regularization_error: bool = False

    class Minimal(Solver):
        Params = Plain

        def solve(self, problem, initial=None):
            raise AssertionError("not called")

    ngf, _ = _ngf_problem()
    solver = Minimal(Plain())
    assert solver.predict(ngf, np.zeros(20), ngf.rheology) is None  # no predictor: drivers re-solve
    assert solver.estimates_regularization_error is True
    Minimal.Params = Opted
    assert Minimal(Opted()).estimates_regularization_error is False  # solver.regularization_error: false
    assert Minimal(Opted()).regularization_error_method == "auto"  # not declared: the driver's own choice
    assert solver.name == "Minimal"  # unregistered: its class name


def test_the_default_stability_analysis_is_none_for_a_local_law_and_signed_for_ngf():
    import math

    from rheoflow.config import load_config
    from rheoflow.solvers.base import Solver

    problem, cfg = _ngf_problem()
    solver = cfg.solver.cls(cfg.solver.params)
    scene = cfg.geometry.cls(cfg.geometry.params, cfg.material)
    tan = np.full(problem.shape, math.tan(math.radians(25.0)))
    assert solver.static_growth_rate(problem, tan) > 0  # 1 cm at 25 deg: above h_stop, the static layer is unstable
    local = load_config({"geometry": {"kind": "inclined_plane"}, "solver": {"cells": 20}})
    law = local.build_rheology()
    assert Solver.static_growth_rate(solver, scene.problem(law, (20,)), tan) is None
    assert scene.analysis(scene.problem(law, (20,)), solver) == {}  # no stopping height for mu(I)
    h_stop = scene.analysis(problem, solver)["h_stop"]
    assert 0 < h_stop < scene.params.depth
