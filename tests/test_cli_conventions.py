"""Command-line conventions: --version, python -m rheoflow, --debug on either side of the verb and
keeping the exit code, a study file given to run/validate (and a run config to study), one output
policy for every verb, checked before any work."""
import os
import subprocess
import sys
import types
from importlib.metadata import version
from pathlib import Path

import pytest

from rheoflow import cli as cli_module
from rheoflow.errors import ConfigError, NoSteadyFlowError, NotConvergedError

ROOT = Path(__file__).resolve().parents[1]
STUDIES = sorted((ROOT / "configs" / "studies").glob("*.yaml"))
RUN_CONFIG = ROOT / "configs" / "inclined_plane" / "bagnold_glass_25deg.yaml"


def _python_m(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "rheoflow", *map(str, argv)], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def test_version_from_the_command_and_from_python_m():
    done = _python_m("--version")
    assert done.returncode == 0 and done.stdout == f"rheoflow {version('rheoflow')}\n"


def test_version_in_process(capsys):
    with pytest.raises(SystemExit) as stop:
        cli_module.main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.startswith("rheoflow ")


def test_python_m_rheoflow_is_the_command(tmp_path):
    done = _python_m("validate", "--set", "geometry.theta_deg=24")
    assert done.returncode == 0 and "theta_deg: 24" in done.stdout
    done = _python_m("validate", tmp_path / "nope.yaml")
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "not found" in done.stderr
    done = _python_m("--help")
    assert done.returncode == 0 and "flowcurve" in done.stdout


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_either_side_of_the_verb_keeps_exit_2(cli, tmp_path, where):
    config = tmp_path / "nope.yaml"
    argv = ["--debug", "validate", config] if where == "before" else ["validate", "--debug", config]
    code, out, err = cli(*argv)
    assert code == 2 and out == ""
    assert "Traceback (most recent call last)" in err and "raise ConfigError" in err
    assert err.strip().splitlines()[-1] == f"rheoflow: error: config file {config} not found"


def test_without_debug_no_traceback(cli, tmp_path):
    code, _, err = cli("validate", tmp_path / "nope.yaml")
    assert code == 2 and "Traceback" not in err and err.count("\n") == 1


@pytest.mark.parametrize("error, code", [(ConfigError("bad"), 2), (NoSteadyFlowError("no flow"), 3),
                                         (NotConvergedError("stalled"), 4)])
def test_debug_keeps_every_exit_code(cli, monkeypatch, error, code):
    def fail(args):
        raise error

    monkeypatch.setattr(cli_module, "_load_run_config", fail)
    for argv in (["validate", "--debug"], ["--debug", "validate"], ["validate"]):
        got, _, err = cli(*argv)
        assert got == code, argv
        assert err.strip().splitlines()[-1] == f"rheoflow: error: {error}"
        assert ("Traceback" in err) == ("--debug" in argv)


def test_internal_error_is_exit_1_with_or_without_debug(cli, monkeypatch):
    def bug(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(cli_module, "_load_run_config", bug)
    code, _, err = cli("validate")
    assert code == 1 and err == "rheoflow: internal error: ZeroDivisionError: a bug (rerun with --debug for the traceback)\n"
    code, _, err = cli("validate", "--debug")
    assert code == 1 and "Traceback" in err
    assert err.strip().splitlines()[-1] == "rheoflow: internal error: ZeroDivisionError: a bug"


def test_sys_exit_inside_a_verb_is_an_internal_error(cli, monkeypatch):
    def leaves(args):
        sys.exit(0)

    monkeypatch.setattr(cli_module, "_load_run_config", leaves)
    code, _, err = cli("validate")
    assert code == 1 and "SystemExit(0)" in err and err.count("\n") == 1


@pytest.mark.parametrize("study", STUDIES, ids=lambda p: p.stem)
@pytest.mark.parametrize("verb", ["run", "validate"])
def test_a_study_file_given_to_run_or_validate_says_so(cli, tmp_path, monkeypatch, verb, study):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(verb, study)
    assert code == 2 and out == ""
    assert err == f"rheoflow: error: {study} is a study file: use rheoflow study {study}\n"
    assert not list(tmp_path.iterdir())


def test_a_study_file_given_to_flowcurve_says_so(cli):
    study = STUDIES[0]
    code, _, err = cli("flowcurve", study, "--points", "2")
    assert code == 2 and err == f"rheoflow: error: {study} is a study file: use rheoflow study {study}\n"


def test_a_run_config_given_to_study_says_so(cli, tmp_path, monkeypatch):
    config = RUN_CONFIG
    monkeypatch.chdir(tmp_path)
    code, _, err = cli("study", config)
    assert code == 2 and err == f"rheoflow: error: {config} is a run config: use rheoflow run {config}\n"
    assert not list(tmp_path.iterdir())


def test_file_kind():
    from rheoflow.study.schema import file_kind

    assert file_kind({"base": {}, "sweep": {}}) == "study"
    assert file_kind({"name": "x", "plots": []}) == "study"
    assert file_kind({"geometry": {}, "output": {}}) == "run"
    assert file_kind({"geometry": {}, "sweep": {}}) is None  # a mix: the schema reports it
    assert file_kind({"output": "x"}) is None and file_kind({}) is None


def test_a_misspelled_study_key_is_still_reported_by_the_study_schema(cli, tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text("base: {geometry: {kind: inclined_plane}}\nswep: {}\n")
    code, _, err = cli("study", study, "--dry-run")
    assert code == 2 and err == "rheoflow: error: swep: unknown key (did you mean sweep?)\n"


# -- one output policy ---------------------------------------------------------------------------

@pytest.fixture
def no_solve(monkeypatch):
    """Replace rheoflow.api for the run verb: a solve fails the test."""
    fake = types.ModuleType("rheoflow.api")

    def run(*args, **kwargs):
        raise AssertionError("solved although the output could not be written")

    fake.run = run
    monkeypatch.setitem(sys.modules, "rheoflow.api", fake)


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rheoflow: error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("overwrite", [[], ["--overwrite"]])
def test_run_refuses_a_folder_as_output_before_solving(cli, tmp_path, no_solve, overwrite):
    folder = tmp_path / "results"
    folder.mkdir()
    code, out, err = cli("run", "-o", folder, "--set", "solver.cells=20", *overwrite)
    assert code == 2 and out == ""
    assert _one_error_line(err) == f"rheoflow: error: output {folder} is a folder; give a file path (-o)"
    assert not list(folder.iterdir())


@pytest.mark.parametrize("below", ["x.h5", "sub/x.h5"])
def test_run_refuses_an_output_under_a_file_before_solving(cli, tmp_path, no_solve, below):
    blocker = tmp_path / "notes.txt"
    blocker.write_text("keep")
    code, out, err = cli("run", "-o", blocker / below, "--set", "solver.cells=20", "--overwrite")
    assert code == 2 and out == ""
    assert _one_error_line(err) == f"rheoflow: error: output {blocker / below}: {blocker} is a file, not a folder"
    assert blocker.read_text() == "keep"


def test_run_refuses_a_folder_it_cannot_write_before_solving(cli, tmp_path, no_solve, monkeypatch):
    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    # root may write anywhere, so the refusal is simulated where os.access answers for the folder
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == locked else real(p, mode, **kw))
    for target in (locked / "x.h5", locked / "new" / "x.h5"):
        code, out, err = cli("run", "-o", target, "--set", "solver.cells=20")
        assert code == 2 and out == ""
        assert _one_error_line(err) == f"rheoflow: error: output {target}: the folder {locked} is not writable"
    assert not list(locked.iterdir())


@pytest.mark.skipif(sys.platform == "win32" or __import__("os").geteuid() == 0,
                    reason="needs POSIX permissions that bind the user (not root)")
def test_run_refuses_a_read_only_folder_for_real(cli, tmp_path, no_solve):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        code, _, err = cli("run", "-o", locked / "x.h5", "--set", "solver.cells=20")
    finally:
        locked.chmod(0o755)
    assert code == 2 and "is not writable" in _one_error_line(err)


def test_check_output_accepts_new_files_and_folders_to_be_made(tmp_path):
    assert cli_module.check_output(tmp_path / "a" / "b" / "x.h5") == tmp_path / "a" / "b" / "x.h5"
    existing = tmp_path / "x.h5"
    existing.write_bytes(b"")
    assert cli_module.check_output(existing, overwrite=True) == existing
    with pytest.raises(ConfigError, match=r"exists; choose another path \(--figure\) or pass --overwrite$"):
        cli_module.check_output(existing, option="--figure")
    assert not (tmp_path / "a").exists()  # checking makes nothing


def test_study_refuses_an_output_folder_that_is_a_file(cli, tmp_path, monkeypatch):
    study = tmp_path / "s.yaml"
    study.write_text("base: {geometry: {kind: simple_shear, wall_velocity: 0.1}}\nsweep: {product: {geometry.pressure: [100.0]}}\n")
    blocker = tmp_path / "out"
    blocker.write_text("keep")
    import rheoflow.study.runner as runner

    monkeypatch.setattr(runner, "run_study", lambda *a, **k: pytest.fail("ran although the folder is a file"))
    code, _, err = cli("study", study, "-o", blocker)
    assert code == 2 and _one_error_line(err) == f"rheoflow: error: output folder {blocker} is a file; give a folder (-o)"
    code, _, err = cli("study", study, "-o", blocker / "sub")
    assert code == 2 and _one_error_line(err) == f"rheoflow: error: output {blocker / 'sub'}: {blocker} is a file, not a folder"
    assert blocker.read_text() == "keep"


# -- flowcurve: the figure is never overwritten silently -----------------------------------------

def test_flowcurve_figure_refuses_to_overwrite_before_computing(cli, tmp_path):
    fig = tmp_path / "fig1.png"
    fig.write_bytes(b"keep")
    table = tmp_path / "t.csv"
    code, out, err = cli("flowcurve", "--points", "3", "--figure", fig, "-o", table)
    assert code == 2 and out == ""
    assert _one_error_line(err) == f"rheoflow: error: output {fig} exists; choose another path (--figure) or pass --overwrite"
    assert fig.read_bytes() == b"keep" and not table.exists()  # nothing written, not even the table


def test_flowcurve_table_and_figure_under_a_file_or_a_folder(cli, tmp_path):
    blocker = tmp_path / "f"
    blocker.write_text("")
    code, _, err = cli("flowcurve", "--points", "3", "-o", blocker / "t.csv")
    assert code == 2 and "is a file, not a folder" in _one_error_line(err)
    code, _, err = cli("flowcurve", "--points", "3", "--figure", tmp_path, "--overwrite")
    assert code == 2 and _one_error_line(err) == f"rheoflow: error: output {tmp_path} is a folder; give a file path (--figure)"


def test_flowcurve_figure_overwrites_with_overwrite(cli, tmp_path):
    pytest.importorskip("matplotlib")
    fig = tmp_path / "fig1.png"
    fig.write_bytes(b"old")
    code, out, _ = cli("flowcurve", "--points", "3", "--figure", fig, "--overwrite")
    assert code == 0 and str(fig) in out and fig.read_bytes()[:4] == b"\x89PNG"


def test_flowcurve_figure_function_refuses_an_existing_file(tmp_path):
    from rheoflow.flowcurve import figure

    fig = tmp_path / "f.png"
    fig.write_bytes(b"keep")
    with pytest.raises(ConfigError, match="--overwrite"):
        figure([], fig, "inertial_number")
    assert fig.read_bytes() == b"keep"


def test_plot_uses_the_same_policy(cli, tmp_path):
    result = tmp_path / "r.h5"
    result.write_bytes(b"not really a result")
    image = tmp_path / "r.png"
    image.write_bytes(b"keep")
    code, _, err = cli("plot", result)
    assert code == 2 and _one_error_line(err) == f"rheoflow: error: output {image} exists; choose another path (-o) or pass --overwrite"
    code, _, err = cli("plot", result, "-o", tmp_path, "--overwrite")
    assert code == 2 and "is a folder" in _one_error_line(err)
    assert image.read_bytes() == b"keep"


def test_the_main_job_never_imports_scipy_optimize():
    """Start-up (issue 14): scipy.optimize alone costs ~0.2 s; nothing on the main job's path needs it."""
    import subprocess
    import sys

    code = "import sys, rheoflow; rheoflow.run(None); print('scipy.optimize' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "False"
