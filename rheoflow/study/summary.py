"""``summary.csv``: one row per case, in sweep order.

Columns: ``case`` (the file name without ``.h5``), ``hash`` (of the resolved config), ``status``
(``ok``, ``not_converged``, ``no_steady_flow``, ``failed``, ``not_run``), ``reused`` (the result file
existed and was read instead of solved), the swept keys (dotted), every scalar diagnostic any case
produced (union, alphabetical), ``converged``, ``iterations``, ``linear_solves``, ``discretization``
(the one that answered, as the result records it; empty for an analytic answer), ``residual``,
``wall_time_s``, ``file`` (empty when no result was written) and ``error``. Written atomically (a
temporary file renamed into place) after every finished case, so an interrupted study leaves a table
of what it finished.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

from ..atomic import atomic_write

FIXED_HEAD = ["case", "hash", "status", "reused"]
FIXED_TAIL = ["converged", "iterations", "linear_solves", "discretization", "residual", "wall_time_s", "file", "error"]
SUMMARY_COLUMNS = ("status", "converged", "iterations", "residual", "wall_time_s")
"""The columns a study read back shows of every case (its reprs) and stacks beside the results
(:mod:`rheoflow.study.results`)."""


def columns(rows: list[dict], swept: list[str]) -> list[str]:
    diagnostics = sorted({key for row in rows for key in row.get("diagnostics", {})} - set(FIXED_HEAD)
                         - set(FIXED_TAIL) - set(swept))
    return [*FIXED_HEAD, *swept, *diagnostics, *FIXED_TAIL]


def flatten(row: dict) -> dict:
    out = {k: v for k, v in row.items() if k not in ("diagnostics", "values")}
    out.update(row.get("values", {}))
    out.update(row.get("diagnostics", {}))
    return out


def write(path: Path, rows: list[dict], swept: list[str]) -> Path:
    cols = columns(rows, swept)

    def table(tmp):
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
            writer.writeheader()
            for row in rows:
                writer.writerow({k: _cell(v) for k, v in flatten(row).items()})

    return atomic_write(path, table, overwrite=True)


def read(path: Path) -> list[dict]:
    """The table back, numbers as floats where they parse."""
    with open(path, newline="") as f:
        return [{k: _parse(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _cell(value):
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple)):
        return "x".join(str(v) for v in value)
    return value


def _parse(text: str):
    if text in ("True", "False"):
        return text == "True"
    try:
        return float(text)
    except ValueError:
        return text
