"""Summaries say the answer (simple shear: stress, friction, I; analytic: no solve, never a nan
residual; the heap's Q* points to its slope sensitivity), and every verb that writes follows the one
output policy (no overwrite without --overwrite, checked before any work)."""
import pytest

import rheoflow
from rheoflow.errors import ConfigError


def lines(result) -> dict:
    return {line[:19].strip(): line[19:].strip() for line in result.summary().splitlines()}


def test_analytic_simple_shear_summary_gives_stress_friction_and_inertial_number():
    r = rheoflow.run({"geometry": {"kind": "simple_shear", "gravity": False, "shear_stress": 45.0}})
    text = r.summary()
    assert "nan" not in text and "analytic, no solve" in text
    row = lines(r)
    assert row["shear stress"] == "45 Pa" and row["friction mu"] == "0.45"
    assert float(row["inertial number I"]) == pytest.approx(r.diagnostics["inertial_number"], rel=1e-5)
    assert row["solver"].startswith("analytic; ")


def test_solved_simple_shear_summary_keeps_its_residual():
    r = rheoflow.run({"geometry": {"kind": "simple_shear", "gravity": True, "wall_velocity": 0.05}, "solver": {"cells": 40}})
    row = lines(r)
    assert "relative residual" in row["converged"] and "nan" not in row["converged"]
    assert float(row["friction mu"]) == pytest.approx(r.diagnostics["friction"], rel=1e-5)


def test_heap_q_star_at_an_imposed_slope_points_to_the_slope_sensitivity():
    r = rheoflow.run({"geometry": {"kind": "heap", "theta_deg": 23.0}, "solver": {"cells": [8, 10]}})
    assert "docs/heap.md" in lines(r)["Q*"]
    plane = rheoflow.run({"solver": {"cells": 20}})
    assert "docs/heap.md" not in plane.summary()


def test_fig3_config_says_why_its_q_star_differs_from_the_paper():
    from pathlib import Path

    text = (Path(__file__).parents[1] / "configs" / "heap" / "jop2006_fig3.yaml").read_text()
    assert "Q* = 15.2" in text and "19.07" in text and "19.67" in text and "docs/heap.md" in text and "22.43 deg" in text


def test_bench_refuses_an_existing_report_before_measuring(cli, tmp_path, monkeypatch):
    from rheoflow.bench import work_precision

    report = tmp_path / "performance.md"
    report.write_text("keep")
    monkeypatch.setattr(work_precision, "run_scene", lambda scene: pytest.fail("measured before the check"))
    code, _, err = cli("bench", "--quick", "--scenes", "newtonian_film", "--no-throughput", "--report", report)
    assert code == 2 and "exists" in err and "--overwrite" in err and report.read_text() == "keep"


def test_bench_refuses_a_report_folder_that_is_a_file(cli, tmp_path):
    (tmp_path / "performance").write_text("a file")
    code, _, err = cli("bench", "--replot", "--report", tmp_path / "performance.md")
    assert code == 2 and "is a file" in err


def test_transient_figure_command_refuses_to_overwrite(tmp_path, capsys):
    from rheoflow.plot_transient import main

    image = tmp_path / "t.png"
    image.write_bytes(b"keep")
    assert main([str(tmp_path / "r.h5"), str(image)]) == 2
    assert "exists" in capsys.readouterr().err and image.read_bytes() == b"keep"
    with pytest.raises(ConfigError, match="exists"):
        from rheoflow.atomic import check_output

        check_output(image)


def test_the_summary_rows_are_the_scenes_own_and_survive_the_file(tmp_path):
    # the scene names its answers (Geometry.headline); the result only prints them, also once loaded
    r = rheoflow.run({"geometry": {"kind": "heap", "theta_deg": 23.0}, "solver": {"cells": [8, 10]}},
                     output=tmp_path / "h.h5")
    keys = [key for key, _, _ in r.headline()]
    assert keys[:3] == ["surface_velocity_max", "flow_rate", "Q_star"]
    back = rheoflow.load(tmp_path / "h.h5")
    assert back.headline() == r.headline()
    strip = lambda text: [line for line in text.splitlines() if not line.startswith("wall time")]  # noqa: E731
    assert strip(back.summary()) == strip(r.summary())
