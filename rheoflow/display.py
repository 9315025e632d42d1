"""Short text and HTML views of a result and of a loaded study, for terminals and notebooks.

``repr(result)`` is a few lines (scene, law, solver, grid, outcome, the main diagnostics with units),
never the arrays; ``_repr_html_`` is the same as a small table. :meth:`rheoflow.result.Result.summary`
stays the full report the CLI prints.
"""
from __future__ import annotations

from html import escape

import numpy as np

SHOWN = 4


def main_diagnostics(result) -> list[tuple[str, str]]:
    """Up to four scalar diagnostics, the scene's observables first, as (name, "value unit")."""
    numeric = {k: v for k, v in result.diagnostics.items()
               if isinstance(v, (int, float, np.number)) and not isinstance(v, bool)}
    first = [key for key, _, _ in result.headline() if key in numeric]  # the scene's answers (Geometry.headline)
    first += [k for k in ("l2_error",) if k in numeric]  # then the accuracy of any answer
    order = first + [k for k in numeric if k not in first]
    rows = []
    for key in order[:SHOWN]:
        unit = result.unit(f"/diagnostics/{key}")
        rows.append((key, f"{numeric[key]:.6g}" + ("" if unit == "1" else f" {unit}")))
    return rows


def solver_text(a) -> str:
    """The ``solver`` row of a result's reports: solver, strategy and, on a mesh, the discretisation
    (``(auto)`` where ``solver.discretization: auto`` chose it)."""
    text = " ".join(filter(None, (str(a.get("solver", "?")), a.get("strategy"))))
    if "discretization" in a and a.get("solver") != "analytic":
        text += f" on {a['discretization']}" + (" (auto)" if str(a.get("discretization_choice", "")).startswith("auto")
                                               else "")
    return text


def _rows(result) -> list[tuple[str, str]]:
    a = result.attrs
    dims = result.dims
    grid = " x ".join(f"{name} {len(result.mesh[name])}" for name in dims) if dims else "0-D (homogeneous)"
    outcome = f"{result.converged} after {result.iterations} iterations"
    if len(result.residual_history):
        outcome += f", residual {result.residual:.2e}"
    rows = [("scene", str(a.get("geometry", "?"))), ("law", str(a.get("rheology", "?"))),
            ("solver", solver_text(a)),
            ("grid", grid),
            ("converged", outcome)]
    if result.time:
        rows.append(("time", f"{len(next(iter(result.time.values())))} steps, {len(result.snapshots.get('t', []))} snapshots"))
    return rows + main_diagnostics(result)


def result_text(result) -> str:
    rows = _rows(result)
    width = max(len(k) for k, _ in rows)
    return "\n".join(["<rheoflow.Result>"] + [f"  {k:<{width}}  {v}" for k, v in rows])


def result_html(result) -> str:
    body = "".join(f"<tr><th style='text-align:left'>{escape(k)}</th><td style='text-align:left'>{escape(v)}</td></tr>"
                   for k, v in _rows(result))
    return f"<div><b>rheoflow.Result</b><table>{body}</table></div>"


def _study_head(study) -> list[str]:
    tally = study.table["status"].value_counts().to_dict()
    counts = ", ".join(f"{n} {status}" for status, n in tally.items())
    dims = " x ".join(f"{name} ({len(group[name])})" for name, group in study.sweep_dims) or "(no sweep)"
    return [f"study {study.name}: {len(study.table)} cases ({counts})", f"swept {dims}", f"folder {study.folder}"]


def _study_columns(study) -> list[str]:
    from .study.summary import SUMMARY_COLUMNS

    named = _headline_keys(study)
    diag = [c for c in study.table.columns if c in named]
    return [*study.swept, *diag, *SUMMARY_COLUMNS[:1]]


def _headline_keys(study) -> list[str]:
    """The scene's headline diagnostics (root attribute ``headline``) of the study's first written case,
    read from its attributes alone; none for files from before it was recorded."""
    import h5py

    from .config import load_yaml_text

    for name in study.table.get("file", []):
        if name and (study.folder / name).is_file():
            with h5py.File(study.folder / name, "r") as f:
                return list(load_yaml_text(str(f.attrs.get("headline", "") or "{}")))
    return []


def study_text(study) -> str:
    return "\n".join(["<rheoflow.StudyResults>"] + [f"  {line}" for line in _study_head(study)])


def study_html(study) -> str:
    head = "<br>".join(escape(line) for line in _study_head(study))
    table = study.table[_study_columns(study)].to_html(max_rows=20)
    return f"<div><b>rheoflow study</b><br>{head}{table}</div>"
