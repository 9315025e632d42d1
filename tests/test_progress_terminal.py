"""Progress on a terminal (a fake TTY stream): a study draws one line, its workers none; a transient
run that stops at a steady state ends its bar at 100 % and says when."""
import io
import sys

import pytest

import rheoflow
from rheoflow.study import load_study, run_study


class Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture(autouse=True)
def progress_as_users_get_it(monkeypatch):
    monkeypatch.setenv("RHEOFLOW_PROGRESS", "auto")  # tests/conftest.py turns it off for the rest of the suite


def test_study_draws_one_line_naming_the_running_case(monkeypatch, tmp_path):
    tty = Terminal()
    monkeypatch.setattr(sys, "stderr", tty)
    monkeypatch.setenv("COLUMNS", "200")
    study = load_study({"name": "slopes", "base": {"solver": {"cells": 30}},
                        "sweep": {"product": {"geometry.theta_deg": [22.0, 24.0]}}})
    names = [case.name.rsplit("-", 1)[0] for case in study.cases]  # shown without the hash
    run_study(study, tmp_path / "out", scheduler=None, workers=1, plots=False)
    draws = tty.getvalue().split("\r")[1:]
    assert draws and all(d.startswith("study [") for d in draws)  # no solver bar over the study's
    assert f"0/2 done; running {names[0]}" in draws[0]
    assert any(f"1/2 done; running {names[1]}" in d for d in draws)
    assert "2/2 done" in draws[-1] and "100.0%" in draws[-1]
    assert tty.getvalue().count("\n") == 1


def test_a_run_outside_a_study_still_draws_its_own_bar(monkeypatch):
    tty = Terminal()
    monkeypatch.setattr(sys, "stderr", tty)
    rheoflow.run({"solver": {"cells": 30}})
    assert "rheoflow newton [" in tty.getvalue()


def test_transient_bar_ends_at_the_steady_state(monkeypatch):
    tty = Terminal()
    monkeypatch.setattr(sys, "stderr", tty)
    r = rheoflow.run({"rheology": {"model": "newtonian", "viscosity": 1.0},
                      "solver": {"backend": "fipy_transient", "cells": 20, "t_end": 100.0, "steady_rtol": 1e-4}})
    assert r.attrs["steady_state_reached"] and r.attrs["t_final"] < 100.0  # ended early
    last = tty.getvalue().split("\r")[-1]
    assert "100.0%" in last and f"steady at t = {r.attrs['t_final']:.4g} s" in last


def test_a_line_is_cut_to_the_terminal_width(monkeypatch):
    from rheoflow.progress import ProgressBar

    monkeypatch.setenv("COLUMNS", "60")
    tty = Terminal()
    ProgressBar(1.0, label="study", stream=tty).update(0.5, note="x" * 200, force=True)
    assert len(tty.getvalue().strip("\r").removesuffix("\033[K")) == 59  # never wraps, so \r redraws it


def test_each_depth_of_the_automatic_depth_draws_under_its_own_label(monkeypatch):
    """The heap's automatic depth solves several domains; each bar carries its depth, so no bar goes back
    under one label (before: 100 % then 66.7 % twice, all labelled "level 3/3")."""
    import re

    tty = Terminal()
    monkeypatch.setattr(sys, "stderr", tty)
    monkeypatch.setenv("COLUMNS", "200")
    r = rheoflow.run({"geometry": {"kind": "heap", "width": 0.02, "theta_deg": 30.0},
                      "solver": {"cells": [8, 8], "discretization": "fv"}})  # FV deepens this domain twice
    bar = re.compile(r"^(rheoflow newton \[depth ([0-9.e+-]+) m\]) \[[#.]+\] +([0-9.]+)%")
    draws = [bar.match(d) for d in tty.getvalue().split("\r") if d.strip()]
    assert draws and all(draws)
    labels = list(dict.fromkeys(m[1] for m in draws))
    assert len(labels) >= 2  # the domain was deepened at least once
    assert float(draws[-1][2]) == pytest.approx(r.diagnostics["domain_depth"], rel=1e-2)  # the last: the answer's
    shown = {}
    for m in draws:
        assert float(m[3]) >= shown.get(m[1], 0.0), m[0]  # never back within a label
        shown[m[1]] = float(m[3])
