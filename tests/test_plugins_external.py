"""The external plugin in plugins/rheoflow-herschel-bulkley, installed as its own distribution (the
project's test command installs it): listed, runnable in a scene from YAML, unknown to rheoflow's code."""
from pathlib import Path

import yaml

import rheoflow
from rheoflow import registry

ROOT = Path(__file__).parents[1]


def test_listed_with_its_package(cli):
    code, out, _ = cli("list")
    assert code == 0
    line = next(line for line in out.splitlines() if line.split()[:1] == ["herschel_bulkley"])
    assert line.split()[1] == "rheoflow-herschel-bulkley" and "FAILED" not in line


def test_rheoflow_itself_does_not_mention_it():
    sources = (ROOT / "rheoflow").rglob("*.py")
    assert not any("herschel" in path.read_text().lower() for path in sources)
    assert "herschel" not in (ROOT / "pyproject.toml").read_text().split("[tool.pytest")[0].lower()


def test_runs_in_a_scene_from_yaml(tmp_path, cli):
    config = tmp_path / "hb.yaml"
    config.write_text(yaml.safe_dump({"rheology": {"model": "herschel_bulkley", "n": 0.7},
                                      "geometry": {"kind": "inclined_plane", "theta_deg": 30.0},
                                      "solver": {"cells": 40, "rtol": 1e-8}}))
    code, out, _ = cli("run", config, "-o", tmp_path / "hb.h5")
    assert code == 0 and "herschel_bulkley(yield_stress=10, consistency=5, n=0.7)" in out
    result = rheoflow.load(tmp_path / "hb.h5")
    assert result.converged and result.diagnostics["l2_error"] < 1e-3
    assert registry.rheologies.get("herschel_bulkley").__module__ == "rheoflow_herschel_bulkley"
