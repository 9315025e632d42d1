"""Time-series figure of a transient result; a steady result is refused in one line."""
import pytest

import rheoflow
from rheoflow.plot_transient import main


@pytest.fixture(scope="module")
def transient_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("plot") / "film.h5"
    rheoflow.run({"rheology": {"model": "newtonian"}, "solver": {"backend": "fipy_transient", "cells": 40,
                  "t_end": 0.05, "output_times": [0.01, 0.05]}}, output=path)
    return path


def test_figure_written(transient_file, tmp_path):
    pytest.importorskip("matplotlib")
    assert main([str(transient_file), str(tmp_path / "film.png")]) == 0
    assert (tmp_path / "film.png").stat().st_size > 20_000


def test_steady_result_refused(tmp_path, capsys):
    steady = rheoflow.run({"solver": {"cells": 20}}, output=tmp_path / "steady.h5")
    assert not steady.time
    assert main([str(tmp_path / "steady.h5"), str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "no time series" in err and err.count("\n") == 1 and not (tmp_path / "x.png").exists()
