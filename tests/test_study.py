"""Studies: sweep expansion, case naming, bad input, failures, resumption, the summary table."""
from __future__ import annotations

import io
import math
import os
from pathlib import Path

import pytest
import yaml

import rheoflow
from rheoflow.cli import main
from rheoflow.errors import ConfigError
from rheoflow.study import load_study, run_study
from rheoflow.study import runner, summary
from rheoflow.study.progress import Progress

BASE = {"solver": {"cells": 40}, "geometry": {"kind": "inclined_plane", "depth": 0.005}}


def study(sweep, **extra):
    return {"base": BASE, "sweep": sweep, **extra}


def rows_by_case(out):
    return {r["case"]: r for r in summary.read(out / "summary.csv")}


# -- expansion and naming ------------------------------------------------------------------------

def test_product_times_zip_gives_every_combination_in_order():
    s = load_study(study({"product": {"rheology.model": ["mu_i", "newtonian"]},
                          "zip": {"geometry.theta_deg": [22, 24, 26], "geometry.depth": [0.004, 0.005, 0.006]}}))
    assert len(s.cases) == 6
    got = [(c.config.rheology.name, c.config.geometry.params.theta_deg, c.config.geometry.params.depth)
           for c in s.cases]
    assert got[:3] == [("mu_i", 22, 0.004), ("mu_i", 24, 0.005), ("mu_i", 26, 0.006)]
    assert got[3][0] == "newtonian" and got[3][1:] == (22, 0.004)


def test_two_zip_groups_are_two_product_axes():
    s = load_study(study({"zip": [{"geometry.theta_deg": [22, 24]}, {"geometry.depth": [0.004, 0.005, 0.006]}]}))
    assert len(s.cases) == 6


def test_model_block_applies_only_to_its_model_and_the_swept_value_wins():
    s = load_study(study({"product": {"rheology.model": ["mu_i", "newtonian"], "geometry.theta_deg": [22, 24]}},
                         models={"newtonian": {"rheology": {"viscosity": 0.25},
                                               "geometry": {"theta_deg": 10, "depth": 0.002}}}))
    newton = [c.config for c in s.cases if c.config.rheology.name == "newtonian"]
    mu_i = [c.config for c in s.cases if c.config.rheology.name == "mu_i"]
    assert all(c.rheology.params.viscosity == 0.25 and c.geometry.params.depth == 0.002 for c in newton)
    assert [c.geometry.params.theta_deg for c in newton] == [22, 24]
    assert all(c.geometry.params.depth == 0.005 for c in mu_i)


def test_hash_follows_the_resolved_config_not_the_spelling():
    a = load_study(study({"product": {"geometry.theta_deg": [22.0]}})).cases[0]
    # the same run, with a default written out explicitly
    b = load_study({"base": {**BASE, "rheology": {"model": "mu_i", "I0": 0.279}},
                    "sweep": {"product": {"geometry.theta_deg": [22]}}}).cases[0]
    c = load_study({"base": {**BASE, "rheology": {"I0": 0.3}}, "sweep": {"product": {"geometry.theta_deg": [22]}}}).cases[0]
    assert a.hash == b.hash
    assert c.hash != a.hash  # an unswept parameter changed: a new case
    assert a.name.startswith("theta_deg-22")


# -- bad input: one readable line, exit 2, nothing started --------------------------------------

@pytest.mark.parametrize("sweep, expected", [
    ({"product": {"geometry.thetadeg": [22, 23]}}, "sweep key geometry.thetadeg: not a key of the run config; "
                                                   "did you mean geometry.theta_deg?"),
    ({"product": {"geometry.theta_deg": []}}, "sweep.product: geometry.theta_deg: empty list"),
    ({"zip": {"geometry.theta_deg": [22, 23], "geometry.depth": [0.01]}},
     "sweep.zip: zipped lists must have equal lengths (geometry.theta_deg has 2, geometry.depth has 1)"),
    ({"product": {"geometry.theta_deg": [22, -5]}}, "case geometry.theta_deg=-5: geometry.theta_deg:"),
])
def test_bad_sweeps_exit_2_before_anything_runs(tmp_path, capsys, sweep, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(study(sweep), sort_keys=False))
    out = tmp_path / "out"
    assert main(["study", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert expected in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_grid_sequence_across_the_automatic_switch_of_discretisation_is_refused_naming_both():
    heap = {"base": {"geometry": {"kind": "heap", "depth": 0.07526}},
            "sweep": {"product": {"solver.cells": [[72, 80], [400, 201]]}}}  # 40,200 cells: above 40,000
    with pytest.raises(ConfigError) as exc:
        load_study(heap)
    (line,) = str(exc.value).splitlines()
    assert line.startswith("sweep: solver.discretization answers the mu_i heap cases solver.cells=[72, 80] on "
                           "p1_dual") and "solver.cells=[400, 201] on fv (auto: fv (40200 cells" in line
    heap["base"]["solver"] = {"discretization": "fv"}  # pinned: one discretisation
    assert len(load_study(heap).cases) == 2
    laws = {"base": {"geometry": heap["base"]["geometry"], "solver": {"cells": [16, 20]}},
            "sweep": {"product": {"rheology.model": ["mu_i", "newtonian"]}}}  # two laws: each on its own
    assert len(load_study(laws).cases) == 2


def test_unknown_study_key_is_named():
    with pytest.raises(ConfigError, match="study.sweeps: unknown key"):
        load_study({"sweeps": {}})


def test_unreachable_scheduler_is_a_clear_error_and_nothing_is_written(tmp_path, capsys):
    pytest.importorskip("distributed")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(study({"product": {"geometry.theta_deg": [22]}},
                                         executor={"connect_timeout_s": 1})))
    out = tmp_path / "out"
    assert main(["study", str(path), "-o", str(out), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "no Dask scheduler answered at tcp://127.0.0.1:9 within 1 s" in err
    assert not out.exists()


def test_scheduler_that_is_not_an_address(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(study({"product": {"geometry.theta_deg": [22]}})))
    assert main(["study", str(path), "-o", str(tmp_path / "out"), "--scheduler", "myhost"]) == 2
    assert "is not a scheduler address" in capsys.readouterr().err


# -- running -------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """mu(I) and Newtonian at three slopes, one beyond mu(I)'s critical angle; two local workers."""
    out = tmp_path_factory.mktemp("study") / "out"
    s = load_study(study({"product": {"rheology.model": ["mu_i", "newtonian"], "geometry.theta_deg": [22, 25, 40]}},
                         models={"newtonian": {"rheology": {"viscosity": 0.5}}}))
    run_study(s, out, scheduler=None, workers=2, progress=False)
    return s, out


def test_every_case_has_a_row_and_the_failing_case_did_not_stop_the_others(finished):
    s, out = finished
    rows = summary.read(out / "summary.csv")
    assert [r["case"] for r in rows] == [c.name for c in s.cases]
    status = {(r["rheology.model"], r["geometry.theta_deg"]): r["status"] for r in rows}
    assert status.pop(("mu_i", 40)) == "no_steady_flow"
    assert set(status.values()) == {"ok"}
    bad = [r for r in rows if r["status"] == "no_steady_flow"][0]
    assert "critical angle" in bad["error"] and bad["file"] == ""
    assert len(list((out / "cases").glob("*.h5"))) == 5


def test_rows_hold_each_case_own_answer(finished):
    s, out = finished
    for row in summary.read(out / "summary.csv"):
        if row["status"] != "ok":
            continue
        assert row["theta_deg"] == row["geometry.theta_deg"]
        assert row["discretization"] == "fv"  # the answer's, as its result records it (the incline's)
        # each row agrees with the exact solution of its own slope and law (Bagnold; Newtonian film)
        assert row["surface_velocity"] == pytest.approx(row["surface_velocity_exact"], rel=2e-3)
        result = rheoflow.load(out / row["file"])
        assert result.attrs["case_hash"] == row["hash"]
        assert result.diagnostics["flow_rate"] == pytest.approx(row["flow_rate"], rel=1e-14)


def test_newtonian_film_scales_as_sin_theta(finished):
    _, out = finished
    q = {r["geometry.theta_deg"]: r["flow_rate"] for r in summary.read(out / "summary.csv")
         if r["rheology.model"] == "newtonian"}
    assert q[40] / q[22] == pytest.approx(math.sin(math.radians(40)) / math.sin(math.radians(22)), rel=1e-9)


def test_rerun_skips_finished_cases_and_redoes_a_missing_one(finished, tmp_path):
    s, out = finished
    files = sorted((out / "cases").glob("*.h5"))
    stamps = {f.name: os.stat(f).st_mtime_ns for f in files}
    files[0].unlink()
    run_study(s, out, scheduler=None, workers=1, progress=False)
    rows = rows_by_case(out)
    assert rows[files[0].stem]["reused"] is False and rows[files[0].stem]["status"] == "ok"
    for f in files[1:]:
        assert rows[f.stem]["reused"] is True
        assert os.stat(f).st_mtime_ns == stamps[f.name]  # not rewritten


def test_interrupted_study_keeps_finished_cases(tmp_path, monkeypatch):
    s = load_study(study({"product": {"geometry.theta_deg": [22, 23, 24, 25]}}))
    calls = []
    real = runner.run_case

    def interrupted_on_third(config):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(config)

    monkeypatch.setattr(runner, "run_case", interrupted_on_third)
    with pytest.raises(KeyboardInterrupt):
        run_study(s, tmp_path, scheduler=None, workers=1, progress=False)
    rows = summary.read(tmp_path / "summary.csv")
    assert [r["status"] for r in rows] == ["ok", "ok", "not_run", "not_run"]
    monkeypatch.setattr(runner, "run_case", real)
    run_study(s, tmp_path, scheduler=None, workers=1, progress=False)
    assert [r["reused"] for r in summary.read(tmp_path / "summary.csv")] == [True, True, False, False]


def test_progress_bar_counts_done_running_failed():
    stream = io.StringIO()
    bar = Progress(3, 2, enabled=True, stream=stream, pending=["a-1f", "b-2e", "c-3d"])
    assert "0/3 done; running a (+1)" in stream.getvalue()
    bar.finished(True, "b-2e")
    bar.finished(False, "a-1f")
    last = stream.getvalue().split("\r")[-1]
    assert "2/3 done, 1 failed; running c" in last


def test_cli_dry_run_lists_cases(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(study({"product": {"geometry.theta_deg": [22, 23]}})))
    assert main(["study", str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "theta_deg-22-" in out and "2 cases, all valid" in out


def test_plots_are_written_beside_the_table(finished):
    pytest.importorskip("matplotlib")
    s, out = finished
    from rheoflow.study.plots import write_plots
    from rheoflow.study.schema import Plot

    s.schema.plots[:] = [Plot(x="geometry.theta_deg", y=["flow_rate"], group_by="rheology.model"),
                         Plot(profile="u", group_by="rheology.model", name="u_profiles")]
    rows = [{**r, "values": {k: r[k] for k in s.swept}, "diagnostics": {"flow_rate": r["flow_rate"]}}
            for r in summary.read(out / "summary.csv")]
    paths = write_plots(s, out, rows)
    assert [p.name for p in paths] == ["flow_rate_vs_geometry.theta_deg.png", "u_profiles.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)


def test_plot_needs_x_and_y_or_a_profile():
    with pytest.raises(ConfigError, match="study.plots.0: a diagnostics plot needs x and y"):
        load_study({"plots": [{"y": ["flow_rate"]}]})


@pytest.mark.parametrize("path", sorted((Path(__file__).parents[1] / "configs" / "studies").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_shipped_studies_validate(path):
    s = load_study(path)
    assert s.cases and len({c.hash for c in s.cases}) == len(s.cases)


def test_a_diagnostics_plot_draws_its_reference_dashed(tmp_path):
    from rheoflow.figures import pyplot
    from rheoflow.study.plots import _diagnostics
    from rheoflow.study.schema import Plot

    plt = pyplot(required=False)
    if plt is None:
        pytest.skip("needs matplotlib")
    rows = [{"status": "ok", "values": {"rheology.model": m}, "diagnostics": {"x": x, "y": y * x, "ref": x**2}}
            for m, y in (("a", 1.0), ("b", 2.0)) for x in (0.1, 0.2, 0.3)]
    plot = Plot(x="x", y=["y"], reference=["ref"], group_by="rheology.model")
    fig = _diagnostics(plt, plot, tmp_path, rows, rows)  # no result files: labels from the registry alone
    ax = fig.axes[0]
    dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
    assert len(dashed) == 1 and list(dashed[0].get_ydata()) == pytest.approx([0.01, 0.04, 0.09])
    assert len(ax.get_lines()) == 3  # the reference and one series per law
    plt.close(fig)


def test_a_case_that_did_not_converge_is_a_gap_in_its_line_not_bridged(tmp_path):
    import numpy as np

    from rheoflow.figures import pyplot
    from rheoflow.study.plots import _diagnostics
    from rheoflow.study.schema import Plot

    plt = pyplot(required=False)
    if plt is None:
        pytest.skip("needs matplotlib")
    every = [{"status": "ok" if x != 0.2 else "failed", "values": {"rheology.model": "a"},
              "diagnostics": {"x": x, "y": x} if x != 0.2 else {"x": x}} for x in (0.1, 0.2, 0.3)]
    ok = [r for r in every if r["status"] == "ok"]
    fig = _diagnostics(plt, Plot(x="x", y=["y"], group_by="rheology.model"), tmp_path, ok, every)
    (line,) = fig.axes[0].get_lines()
    assert list(line.get_xdata()) == [0.1, 0.2, 0.3]
    y = line.get_ydata()
    assert y[0] == 0.1 and np.isnan(y[1]) and y[2] == 0.3  # matplotlib breaks the line at the NaN
    plt.close(fig)


def test_a_profile_the_scene_says_is_across_walls_reaches_them(monkeypatch):
    """The heap declares V_surf(y) a wall profile (Geometry.wall_profiles): a study's profile plot adds
    the no-slip sidewalls at its ends; the same profile of a scene that declares nothing is left as is."""
    import numpy as np

    import rheoflow
    from rheoflow.geometry.heap import Heap
    from rheoflow.study.plots import _profile
    from rheoflow.study.schema import Plot

    heap = rheoflow.run({"geometry": {"kind": "heap", "theta_deg": 24.0}, "solver": {"cells": [16, 20]}})
    y, v, axis, _ = _profile(heap, Plot(profile="surface_velocity_profile"))
    assert axis == "y" and y[0] == 0 and v[0] == 0 and v[-1] == 0  # both sidewalls (the mirrored half too)
    assert y[-1] == pytest.approx(heap.config["geometry"]["width"])
    assert np.allclose(v[1:-1], heap.profiles["surface_velocity_profile"])
    assert Heap.wall_profiles == {"surface_velocity_profile": "y"}
    monkeypatch.setattr(Heap, "wall_profiles", {})  # a scene that declares none
    _, bare, _, _ = _profile(heap, Plot(profile="surface_velocity_profile"))
    assert len(bare) == len(heap.profiles["surface_velocity_profile"])
