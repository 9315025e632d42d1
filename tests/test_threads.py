"""BLAS threads of rheoflow's solves: pinned by default, configurable, restored afterwards."""
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import rheoflow
from rheoflow.errors import ConfigError
from rheoflow.solvers import linear
from rheoflow.threads import default_threads, pinned


def _blas_threads():
    # cvxopt's wheel (solver.linear_solver: cholmod_gmres) bundles a single-threaded OpenBLAS: 1 always
    return sorted({lib["num_threads"] for lib in threadpool_info()
                   if lib["user_api"] == "blas" and "cvxopt" not in lib["filepath"]})


def test_pinned_limits_the_pool_and_restores_it():
    with threadpool_limits(limits=2, user_api="blas"):
        with pinned(1):
            assert _blas_threads() == [1]
        assert _blas_threads() == [2]


def _threads_seen_by_the_solves(monkeypatch, config):
    seen = []
    solve = linear.SuperLU.solve

    def spy(self, J, rhs):
        seen.extend(_blas_threads())
        return solve(self, J, rhs)

    monkeypatch.setattr(linear.SuperLU, "solve", spy)
    with threadpool_limits(limits=2, user_api="blas"):
        result = rheoflow.run(config)
    return result, set(seen)


HEAP = {"geometry": {"kind": "heap", "depth": 0.02}, "solver": {"cells": [16, 16], "linear_solver": "superlu"}}


def test_every_solve_of_a_run_uses_one_blas_thread_by_default(monkeypatch):
    monkeypatch.delenv("RHEOFLOW_THREADS", raising=False)
    result, seen = _threads_seen_by_the_solves(monkeypatch, HEAP)
    assert result.converged and seen == {1}


def test_solver_threads_and_the_environment_set_the_count(monkeypatch):
    monkeypatch.setenv("RHEOFLOW_THREADS", "2")
    assert default_threads() == 2
    _, seen = _threads_seen_by_the_solves(monkeypatch, HEAP)
    assert seen == {2}
    config = {**HEAP, "solver": {**HEAP["solver"], "threads": 1}}
    _, seen = _threads_seen_by_the_solves(monkeypatch, config)
    assert seen == {1}  # the config key wins over the environment


def test_a_bad_thread_count_is_one_line_naming_the_variable(monkeypatch):
    monkeypatch.setenv("RHEOFLOW_THREADS", "many")
    with pytest.raises(ConfigError, match=r"^RHEOFLOW_THREADS='many': give a thread count"):
        default_threads()
    with pytest.raises(ConfigError, match=r"solver.threads"):
        rheoflow.run({"solver": {"threads": -1}})


@pytest.mark.parametrize("given, preset", [({}, "1"), ({"OPENBLAS_NUM_THREADS": "1"}, "1"),
                                           ({"OMP_NUM_THREADS": "4"}, "None")])
def test_the_cli_preset_fills_the_blas_variables_unless_the_user_gave_another_count(given, preset):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                                             "MKL_NUM_THREADS", "RHEOFLOW_THREADS")}
    code = ("import os, rheoflow.threads as t; t.preset_environment(); "
            "print(t._preset, os.environ.get('MKL_NUM_THREADS'), os.environ.get('OMP_NUM_THREADS'))")
    out = subprocess.run([sys.executable, "-c", code], env={**env, **given}, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == preset
    assert out[1:] == (["1", "1"] if preset == "1" else ["None", "4"])  # a user's other count is left alone
