"""Plugins that misbehave: sys.exit or any exception at import, a class without the component
interface. Each becomes one PluginError naming the entry point and its package (exit 2), is loaded
once, lets `rheoflow list` go on (marked FAILED TO LOAD) and is skipped by `flowcurve --all` with a
warning. KeyboardInterrupt is never swallowed. The fake distributions are
:class:`rheoflow.testing.plugins.FakeDistributions`."""
import csv

import pytest

from rheoflow import registry
from rheoflow.errors import PluginError
from rheoflow.testing.plugins import FakeDistributions

NEWTONIAN = "from rheoflow.rheology.newtonian import Newtonian\n"
GROUPS = {"rheology": "rheoflow.rheologies", "geometry": "rheoflow.geometries", "solver": "rheoflow.solvers"}


@pytest.fixture
def install(tmp_path):
    """``install(dist, entries, modules, kind="rheology")`` puts a fake distribution on sys.path."""
    fakes = FakeDistributions(tmp_path)
    yield lambda dist, entries, modules, kind="rheology": fakes.add(dist, {GROUPS[kind]: entries}, modules)
    fakes.close()
    assert not any(n.startswith("bad_") for reg in registry.REGISTRIES.values() for n in reg.names())


@pytest.mark.parametrize("code, shown", [("0", "sys.exit(0)"), ("3", "sys.exit(3)"), ("", "sys.exit()"),
                                         ("'no licence'", "sys.exit('no licence')")])
def test_sys_exit_at_import_is_a_plugin_error(install, cli, tmp_path, monkeypatch, code, shown):
    install("rf-exiting", {"bad_exit": "rf_exit_mod:Law"}, {"rf_exit_mod": f"import sys\nsys.exit({code})\n"})
    with pytest.raises(PluginError) as err:
        registry.rheologies.get("bad_exit")
    assert str(err.value) == (f"rheology 'bad_exit' from package 'rf-exiting' failed to load (rf_exit_mod:Law): "
                              f"it called {shown} on import")
    monkeypatch.chdir(tmp_path)
    code_, out, stderr = cli("run", "--set", "rheology.model=bad_exit", "-o", "x.h5")
    assert code_ == 2 and out == "" and stderr.count("\n") == 1
    assert stderr.startswith("rheoflow: error: rheology.model: rheology 'bad_exit' from package 'rf-exiting'")
    assert not (tmp_path / "x.h5").exists()


def test_list_goes_on_past_a_plugin_that_exits(install, cli):
    install("rf-exiting", {"bad_exit": "rf_exit_mod:Law"}, {"rf_exit_mod": "import sys\nsys.exit(0)\n"})
    code, out, err = cli("list")
    assert code == 0
    lines = out.splitlines()
    broken = [line for line in lines if line.split()[:1] == ["bad_exit"]]
    assert len(broken) == 1 and "rf-exiting" in broken[0] and "FAILED TO LOAD" in broken[0] and "sys.exit(0)" in broken[0]
    # everything after it is still listed: the other laws, and every geometry and solver
    for name in ("drucker_prager", "mu_i", "newtonian", "inclined_plane", "heap", "fipy"):
        assert any(line.split()[:2] == [name, "rheoflow"] for line in lines), name
    assert lines.index("solver:") > lines.index(broken[0])
    assert err == "rheoflow: warning: 1 component(s) failed to load: rheology bad_exit\n"


def test_an_exception_at_import_is_a_plugin_error_and_loaded_once(install, tmp_path):
    log = tmp_path / "imports.log"
    install("rf-raising", {"bad_raise": "rf_raise_mod:Law"},
            {"rf_raise_mod": f"open({str(log)!r}, 'a').write('imported\\n')\nraise RuntimeError('no GPU found')\n"})
    for _ in range(3):
        with pytest.raises(PluginError, match=r"^rheology 'bad_raise' from package 'rf-raising' failed to load "
                                              r"\(rf_raise_mod:Law\): RuntimeError: no GPU found$"):
            registry.rheologies.get("bad_raise")
    assert log.read_text() == "imported\n"  # the broken module is not executed on every lookup
    registry.rheologies.refresh()
    with pytest.raises(PluginError):
        registry.rheologies.get("bad_raise")
    assert log.read_text() == "imported\n" * 2  # refresh() forgets the failure too


def test_keyboard_interrupt_is_not_swallowed(install):
    install("rf-interrupted", {"bad_interrupt": "rf_int_mod:Law"}, {"rf_int_mod": "raise KeyboardInterrupt\n"})
    with pytest.raises(KeyboardInterrupt):
        registry.rheologies.get("bad_interrupt")


CLASSES = {
    "a class without Params": ("from rheoflow.rheology.base import Rheology\n"
                               "class Law(Rheology):\n    '''No Params.'''\n",
                               "Law has no Params (the pydantic model of its parameters)"),
    "Params not a model": (NEWTONIAN + "class Law(Newtonian):\n    Params = dict\n",
                           "Law.Params is not a pydantic model (got <class 'dict'>)"),
    "not a rheology": ("from pydantic import BaseModel\nclass Law:\n    class Params(BaseModel):\n        pass\n",
                       "Law does not subclass rheoflow.rheology.base.Rheology"),
    "not a class": ("def Law():\n    pass\n", "it is a function, not a class"),
}


@pytest.mark.parametrize("name", CLASSES)
def test_a_class_without_the_interface_is_a_one_line_plugin_error(name, install, cli):
    source, reason = CLASSES[name]
    install("rf-incomplete", {"bad_law": "rf_incomplete_mod:Law"}, {"rf_incomplete_mod": source})
    with pytest.raises(PluginError) as err:
        registry.rheologies.get("bad_law")
    assert str(err.value) == (f"rheology 'bad_law' from package 'rf-incomplete' is not a rheoflow rheology "
                              f"(rf_incomplete_mod:Law): {reason}")
    code, out, stderr = cli("validate", "--set", "rheology.model=bad_law")
    assert code == 2 and out == "" and stderr.count("\n") == 1 and "rf-incomplete" in stderr


def test_a_geometry_and_a_solver_are_checked_against_their_own_base(install):
    law = "from rheoflow.rheology.newtonian import Newtonian as Thing\n"
    install("rf-wrong-kind", {"bad_geometry": "rf_wrong_geo:Thing"}, {"rf_wrong_geo": law}, kind="geometry")
    with pytest.raises(PluginError, match=r"^geometry 'bad_geometry' from package 'rf-wrong-kind' is not a rheoflow "
                                          r"geometry \(rf_wrong_geo:Thing\): Newtonian does not subclass "
                                          r"rheoflow\.geometry\.base\.Geometry$"):
        registry.geometries.get("bad_geometry")
    install("rf-no-params-solver", {"bad_solver": "rf_wrong_solver:Solver"},
            {"rf_wrong_solver": "from rheoflow.solvers.base import Solver as _Base\n"
                                "class Solver(_Base):\n    def solve(self, problem, initial=None):\n        pass\n"},
            kind="solver")
    with pytest.raises(PluginError, match=r"Solver has no Params"):
        registry.solvers.get("bad_solver")


def test_builtins_have_the_interface():
    for reg in registry.REGISTRIES.values():
        for name in reg.names():
            assert reg.interface_problem(reg.get(name)) is None, name


def test_flowcurve_all_skips_a_broken_law_with_a_warning(install, cli, tmp_path):
    install("rf-exiting", {"bad_exit": "rf_exit_mod:Law"}, {"rf_exit_mod": "import sys\nsys.exit(1)\n"})
    install("rf-incomplete", {"bad_law": "rf_incomplete_mod:Law"},
            {"rf_incomplete_mod": "from rheoflow.rheology.base import Rheology\nclass Law(Rheology):\n    pass\n"})
    out = tmp_path / "all.csv"
    code, stdout, err = cli("flowcurve", "--all", "--points", "2", "-o", out)
    assert code == 0 and str(out) in stdout
    warnings = err.splitlines()
    assert warnings == [  # in name order
        "rheoflow: warning: flowcurve --all: skipping bad_exit: rheology 'bad_exit' from package 'rf-exiting' "
        "failed to load (rf_exit_mod:Law): it called sys.exit(1) on import",
        "rheoflow: warning: flowcurve --all: skipping bad_law: rheology 'bad_law' from package 'rf-incomplete' "
        "is not a rheoflow rheology (rf_incomplete_mod:Law): Law has no Params (the pydantic model of its parameters)"]
    laws = {row["law"] for row in csv.DictReader(out.open())}
    assert {"mu_i", "newtonian", "bingham"} <= laws and not {"bad_exit", "bad_law"} & laws


def test_flowcurve_names_a_broken_law_asked_for(install, cli):
    install("rf-exiting", {"bad_exit": "rf_exit_mod:Law"}, {"rf_exit_mod": "import sys\nsys.exit(1)\n"})
    code, _, err = cli("flowcurve", "--law", "bad_exit", "--all", "--points", "2")
    assert code == 2 and err.count("\n") == 1 and "rf-exiting" in err


def test_flowcurve_all_still_refuses_a_bad_material(cli):
    code, _, err = cli("flowcurve", "--all", "--points", "2", "--set", "material.d=-1")
    assert code == 2 and err == "rheoflow: error: material.d: Input should be greater than 0 (got -1)\n"
