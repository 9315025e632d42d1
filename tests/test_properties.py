"""Property tests of the command line on generated input (issue 13, docs/reliability.md).

For any config or study file hypothesis makes up (known keys with wild values, unknown keys, wrong
types, extreme and non-finite numbers):

- the exit code is one of the documented ones (0, 2, 3, 4), never 1 (an internal error) or a traceback;
- on exit 2 every message line is ``rheoflow: error: KEY: ...`` naming a key of the input (or the file);
- on exit 2 or 3 nothing is written;
- whenever a run is reported converged, every number in its result is finite.

The default profile (tests/conftest.py) keeps this suite to a few seconds; ``RHEOFLOW_HYPOTHESIS=long``
runs many more examples.
"""
from __future__ import annotations

import math
import re

import numpy as np
import yaml
from hypothesis import HealthCheck, assume, example, given, settings, strategies as st

import rheoflow
from rheoflow.drivers.base import ESTIMATES

EXAMPLES = settings.default.max_examples

# -- values ----------------------------------------------------------------------------------------

extreme = st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e-160, 1e160, 1e300, -1e300, 1e308, 5e-324,
                           math.inf, -math.inf, math.nan, 1.0, -1.0, 0.5, 25.0, 1e6])
floats = st.one_of(extreme, st.floats(allow_nan=True, allow_infinity=True, width=64))
scalars = st.one_of(floats, st.integers(-10**20, 10**20), st.booleans(), st.none(),
                    st.text(max_size=12), st.sampled_from(["mu_i", "newtonian", "bingham", "heap", "fipy", "none"]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=6)

KNOWN = {
    "material": ["d", "rho_s", "phi"],
    "rheology": ["model", "mu_s", "mu_2", "I0", "viscosity", "yield_stress", "plastic_viscosity", "regularization"],
    "geometry": ["kind", "theta_deg", "depth", "width", "gap", "pressure", "wall_velocity", "shear_stress"],
    "solver": ["backend", "strategy", "cells", "rtol", "max_iterations", "continuation", "t_end"],
    "output": ["path"],
}
keys = st.one_of(st.sampled_from([f"{s}.{k}" for s, ks in KNOWN.items() for k in ks]),
                 st.sampled_from(list(KNOWN)), st.text(min_size=1, max_size=8).filter(lambda k: "." not in k),
                 st.sampled_from(["int", "float", "-1", "material.int", "solver.list", "rheology.regularization.kind",
                                  "rheology.regularization.scale"]))


def nest(assignments: dict) -> dict:
    data: dict = {}
    for key, value in assignments.items():
        node, parts = data, key.split(".")
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                break
            node = child
        else:
            node[parts[-1]] = value
    return data


configs = st.dictionaries(keys, values, max_size=4).map(nest)
STUDY_KEYS = ["study", "sweep", "sweep key", "case", "base", "executor", "name", "models", "plots", "output"]


def check_messages(code: int, err: str, data: dict) -> None:
    assert "Traceback" not in err and "internal error" not in err, err
    assert code in (0, 2, 3, 4), (code, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert lines, "exit 2 without a message"
        for line in lines:
            assert line.startswith("rheoflow: error: "), line
            where = line.removeprefix("rheoflow: error: ")
            named = {str(k) for k in data} | {repr(str(k)) for k in data} | set(KNOWN) | set(STUDY_KEYS) | {"config"}
            named |= {n.encode("unicode_escape").decode() for n in named}  # as printed, control characters escaped
            starts = any(where.startswith(n + sep) for n in named for sep in ".: ")
            assert starts or ".yaml" in where.split(": ", 1)[0], line  # a key of the input, or the file
            assert len(line) < 2000, line[:200]


def dump(path, data) -> bool:
    try:
        path.write_text(yaml.safe_dump(data))
        return True
    except (yaml.YAMLError, UnicodeEncodeError, ValueError):
        return False


# -- properties ------------------------------------------------------------------------------------

@settings(max_examples=EXAMPLES * 4, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=configs)
def test_validate_answers_with_a_documented_code_and_one_line_per_key(cli, tmp_path, data):
    path = tmp_path / "c.yaml"
    assume(dump(path, data))
    code, _, err = cli("validate", path)
    assert code in (0, 2)
    check_messages(code, err, data)


physical = st.fixed_dictionaries({}, optional={
    "material.rho_s": st.one_of(extreme, st.floats(1e-3, 1e5)),
    "material.d": st.one_of(extreme, st.floats(1e-5, 1e-2)),
    "geometry.theta_deg": st.one_of(extreme, st.floats(15, 40)),
    "geometry.depth": st.one_of(extreme, st.floats(1e-3, 0.1)),
    "rheology.mu_2": st.one_of(extreme, st.floats(0.4, 2)),
    "rheology.I0": st.one_of(extreme, st.floats(1e-3, 1)),
    "rheology.regularization.scale": st.one_of(extreme, st.floats(1e-8, 1e-2)),
    "solver.strategy": st.sampled_from(["newton", "picard"]),
})
models = st.sampled_from([{}, {"rheology.model": "newtonian", "rheology.viscosity": 0.5},
                          {"rheology.model": "bingham"}])


@settings(max_examples=max(10, EXAMPLES // 2), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(params=physical, model=models)
@example(params={"geometry.theta_deg": 1e-160}, model={})  # all creep: regularization_error = +inf, said
def test_runs_are_right_or_say_so(cli, tmp_path, params, model):
    params = {**params, **model}
    if model:  # the laws without mu(I) parameters refuse them: keep the cases that validate
        params = {k: v for k, v in params.items() if not k.startswith(("rheology.mu_2", "rheology.I0"))}
        if model.get("rheology.model") == "newtonian":
            params.pop("rheology.regularization.scale", None)
    data = nest({**params, "solver.cells": 12, "solver.max_iterations": 60})
    path, out = tmp_path / "c.yaml", tmp_path / "r.h5"
    assume(dump(path, data))
    out.unlink(missing_ok=True)
    code, _, err = cli("run", path, "-o", out)
    check_messages(code, err, data)
    if code in (2, 3):
        assert not out.exists()
    if code == 0:
        result = rheoflow.load(out)
        assert result.converged
        for group in (result.fields, result.profiles, result.mesh):
            for name, v in group.items():
                ok = np.isfinite(v) if np.asarray(v).dtype.kind in "fc" else True
                if group is result.fields and name == "viscosity":  # +inf in a rigid cell of an exact answer
                    ok = ok | (np.isposinf(v) & (result.fields["shear_rate"] == 0))
                assert np.all(ok), name
        for name, v in result.diagnostics.items():
            if name in ESTIMATES and isinstance(v, float) and math.isinf(v):
                # all creep: the estimate is +inf by contract, and the result must say so
                assert v > 0 and any("regularisation" in w for w in result.warnings), (name, result.warnings)
                continue
            assert not isinstance(v, float) or math.isfinite(v), name


studies = st.fixed_dictionaries({"sweep": st.fixed_dictionaries({}, optional={
    "product": st.dictionaries(keys, st.lists(values, max_size=3), max_size=2),
    "zip": st.dictionaries(keys, st.lists(values, max_size=3), max_size=2)})},
    optional={"base": configs, "executor": st.dictionaries(st.sampled_from(["workers", "scheduler", "bogus"]),
                                                           values, max_size=1),
              "name": st.one_of(st.text(max_size=5), st.integers())})


@settings(max_examples=EXAMPLES * 2, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=studies)
def test_study_dry_runs_answer_with_a_documented_code_and_write_nothing(cli, tmp_path, data):
    path = tmp_path / "s.yaml"
    assume(dump(path, data))
    before = set(tmp_path.iterdir())
    code, _, err = cli("study", path, "--dry-run", "-o", tmp_path / "out")
    assert code in (0, 2)
    check_messages(code, err, data)
    assert set(tmp_path.iterdir()) == before


small_studies = st.fixed_dictionaries({
    "base": st.fixed_dictionaries({"solver": st.just({"cells": 8})},
                                  optional={"material": st.fixed_dictionaries({}, optional={"rho_s": extreme}),
                                            "geometry": st.fixed_dictionaries({}, optional={"depth": extreme})}),
    "sweep": st.fixed_dictionaries({"product": st.dictionaries(
        st.sampled_from(["geometry.theta_deg", "rheology.mu_2", "material.d", "solver.rtol", "geometry.bogus"]),
        st.lists(st.one_of(extreme, st.floats(20, 30)), min_size=1, max_size=2, unique_by=repr), min_size=1, max_size=1)}),
    "executor": st.just({"workers": 1})})


@settings(max_examples=max(5, EXAMPLES // 4), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=small_studies)
def test_studies_run_or_refuse_and_a_refused_one_writes_nothing(cli, tmp_path, data):
    path, out = tmp_path / "s.yaml", tmp_path / "out"
    assume(dump(path, data))
    if out.exists():
        import shutil

        shutil.rmtree(out)
    code, _, err = cli("study", path, "-o", out, "--no-plots")
    assert code in (0, 2)
    check_messages(code, err, data)
    if code == 2:
        assert not out.exists()
    else:
        from rheoflow.study import summary

        rows = summary.read(out / "summary.csv")
        assert rows and all(r["status"] in ("ok", "not_converged", "no_steady_flow", "failed") for r in rows)
        bugs = [r["error"] for r in rows if re.match(r"[A-Z]\w*(Error|Exception|Exit): ", r["error"])]
        assert not bugs, bugs  # run_case records a bug as "TypeError: ... (file.py:line)"
