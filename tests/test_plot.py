"""``rheoflow plot``: the figure is chosen from what the result holds; errors are one line, exit 2."""
import pytest

import rheoflow
from rheoflow.geometry.heap_figure import cross_section_for, draw_cross_section
from rheoflow.plot import FIGURES, draw_profile, draw_scene_figure, is_profile, scene_figure

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def heap_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("plot") / "heap.h5"
    rheoflow.run({"geometry": {"kind": "heap", "theta_deg": 24.0}, "solver": {"cells": [16, 20]}}, output=path)
    return path


@pytest.fixture(scope="module")
def plane_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("plot") / "plane.h5"
    rheoflow.run({"solver": {"cells": 20}}, output=path)
    return path


def test_dispatch_follows_the_contents(heap_file, plane_file):
    heap, plane = rheoflow.load(heap_file), rheoflow.load(plane_file)
    chosen = [next(draw for accepts, draw in FIGURES if accepts(r)) for r in (heap, plane)]
    assert chosen == [draw_scene_figure, draw_profile] and scene_figure(heap) is draw_cross_section
    assert cross_section_for(heap) is draw_cross_section and cross_section_for(plane) is None
    assert scene_figure(plane) is None and is_profile(plane) and not is_profile(heap)


def test_heap_figure_written_by_the_cli(cli, heap_file, tmp_path):
    out = tmp_path / "heap.png"
    code, stdout, _ = cli("plot", heap_file, "-o", out)
    assert code == 0 and str(out) in stdout
    assert out.stat().st_size > 30_000  # three panels, not an empty canvas


def test_default_output_beside_the_result_and_no_silent_overwrite(cli, plane_file):
    png = plane_file.with_suffix(".png")
    assert cli("plot", plane_file)[0] == 0 and png.stat().st_size > 10_000
    code, _, err = cli("plot", plane_file)
    assert code == 2 and "exists" in err and err.count("\n") == 1
    assert cli("plot", plane_file, "--overwrite")[0] == 0


def test_the_heap_figure_names_how_its_yield_surface_was_read(heap_file):
    from rheoflow.geometry.heap_figure import thickness_criterion

    for discretization, read in (("p1_dual", r"$\dot\gamma > 0$"), ("fv", r"0.001\,\dot\gamma_{max}")):
        exact = rheoflow.run({"geometry": {"kind": "heap", "theta_deg": 24.0},
                              "rheology": {"regularization": {"kind": "none"}},
                              "solver": {"cells": [16, 20], "discretization": discretization}})
        said = thickness_criterion(exact)  # the strain-rate support or rate, not a stress criterion
        assert "exact" in said and read in said, (discretization, said)
    assert thickness_criterion(rheoflow.load(heap_file)) == r"$|\tau| = \tau_y(P)$"


def test_missing_result_is_bad_input(cli, tmp_path):
    code, _, err = cli("plot", tmp_path / "none.h5")
    assert code == 2 and "not found" in err and not (tmp_path / "none.png").exists()


def test_transient_result_goes_to_the_time_series_figure(tmp_path):
    from rheoflow.plot import draw_transient

    r = rheoflow.run({"rheology": {"model": "newtonian"}, "solver": {"backend": "fipy_transient", "cells": 20,
                      "t_end": 0.02, "output_times": [0.02]}})
    assert next(draw for accepts, draw in FIGURES if accepts(r)) is draw_transient
