"""Executor throughput: one study run fresh by each executor, side by side, in cases per second.

Each executor runs every case of the study from scratch into its own temporary folder, and the
time is the whole :func:`rheoflow.study.run_study` call (pool or cluster start-up included: that is
what a user waits for). The executors run in turn, ``repeat`` rounds interleaved, and each keeps its
best round: on a shared machine other work slows some rounds, never speeds one up. Ratios against
the single-process run are the result; absolute rates drift with the load.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from ..study.runner import SUMMARY, load_study, run_study
from ..study import summary

EXECUTORS = [("local, 1 process", None, 1), ("local, 2 processes", None, 2),
             ("dask LocalCluster, 2 workers", "local", 2)]


REPEAT = 2


def run_throughput(study_path: str | Path, executors=EXECUTORS, repeat: int = REPEAT) -> list[dict]:
    """The best of ``repeat`` interleaved rounds for each executor."""
    rounds = [_round(study_path, executors) for _ in range(repeat)]
    best = [min((r[k] for r in rounds), key=lambda row: row["wall_time_s"] if row["ok"] else float("inf"))
            for k in range(len(executors))]
    serial = best[0]["wall_time_s"]
    for row in best:
        row["speedup"] = serial / row["wall_time_s"]
    return best


def _round(study_path, executors) -> list[dict]:
    study = load_study(study_path)
    rows = []
    for label, scheduler, workers in executors:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            try:
                out = run_study(study, Path(tmp) / "out", scheduler=scheduler, workers=workers, progress=False,
                                plots=False)
            except Exception as exc:  # an absent extra is reported in the table, not fatal
                rows.append({"executor": label, "cases": len(study.cases), "wall_time_s": float("nan"),
                             "cases_per_s": float("nan"), "ok": 0, "error": f"{type(exc).__name__}: {exc}"})
                continue
            elapsed = time.perf_counter() - start
            table = summary.read(out / SUMMARY)
        rows.append({"executor": label, "cases": len(table), "wall_time_s": elapsed,
                     "cases_per_s": len(table) / elapsed, "ok": sum(r["status"] == "ok" for r in table),
                     "error": ""})
    return rows
