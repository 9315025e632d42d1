"""Running a study: validate every case, skip the finished ones, run the rest, keep a table.

Safety rules (issue 6):

- every case is validated before any starts (:func:`rheoflow.study.sweep.expand`);
- a case whose result file ``cases/<name>-<hash>.h5`` exists is not solved again: its row is read
  back from the file (the hash in the name is that of the resolved config, so any change of
  parameters gives a new file);
- a failing case is recorded with its error and does not stop the others;
- each result is written atomically (:meth:`Result.save`) by this process as soon as its case
  finishes, and ``summary.csv`` is rewritten atomically after every case: an interrupted study loses
  no finished case.
"""
from __future__ import annotations

import contextlib
import os
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydantic import ValidationError

from ..atomic import remove_stale, special_kind, write_text
from ..config import format_errors, read_yaml, show_value
from ..errors import ConfigError, NoSteadyFlowError, RheoflowError
from . import summary
from .executors import executor_for
from .progress import Progress
from .schema import StudySchema
from .sweep import MAX_CASES, Case, count, expand

CASES = "cases"
SUMMARY = "summary.csv"
LOCK = ".lock"


@dataclass
class Study:
    schema: StudySchema
    name: str
    folder: Path  # where the study file lives: relative paths in it are relative to this
    cases: list[Case] = field(default_factory=list)

    @property
    def swept(self) -> list[str]:
        return list(self.cases[0].values) if self.cases else []


def load_study(source, max_cases: int = MAX_CASES, on_count=None) -> Study:
    """Read (a YAML path or a mapping) and validate a study and every one of its cases (at most
    ``max_cases`` of them); ``on_count(name, n)`` hears the number of cases before they are built."""
    if isinstance(source, (str, Path)):
        path = Path(source)
        data, folder, stem = read_yaml(path), path.parent, path.stem
    else:
        data, folder, stem = dict(source), Path("."), "study"
    try:
        schema = StudySchema.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_errors(exc, ("study",) if not isinstance(source, (str, Path)) else ())) from None
    if on_count is not None and count(schema) <= max_cases:  # beyond it, expand says so in its error
        on_count(schema.name or stem, count(schema))
    study = Study(schema, schema.name or stem, folder, expand(schema, folder, max_cases))
    check_names(study)
    return study


NAME_MAX = 255
"""Bytes in a file name (Linux, macOS); a study's files also need room for their temporaries'
``.NAME.<pid>.<random>.tmp`` (:func:`rheoflow.atomic.atomic_write`), :data:`TEMPORARY_ROOM` bytes more."""
TEMPORARY_ROOM = 25


def check_names(study: Study) -> None:
    """Refuse, at validation (``--dry-run`` too), a case or plot whose file name the file system cannot
    hold: it used to pass ``--dry-run``, then abort after the folder was made."""
    longest = NAME_MAX - TEMPORARY_ROOM
    cure = "sweep fewer keys or shorter values (a list value is named by all its items)"
    named = [(f"case {case.name[:40]}...", case.filename, cure) for case in study.cases]
    named += [(f"plots[{k}]", plot.filename, "give it a shorter name") for k, plot in enumerate(study.schema.plots)]
    for what, filename, remedy in named:
        if len(filename.encode()) > longest:
            raise ConfigError(f"{what}: its file name is {len(filename.encode())} bytes, more than the {longest} "
                              f"a study's file may have; {remedy}")


STUDY_FILE = "study.yaml"


def check_folder(out: Path, study: Study) -> None:
    """Before anything runs or is written: every entry the study writes into ``out`` is what the study
    makes of it (``cases`` a folder; ``study.yaml``, ``summary.csv``, ``.lock`` and each plot a regular
    file), else one line naming the entry (a folder edited by hand); and a folder that holds another
    study (its ``study.yaml`` names another study, or another base config) is refused, so that no study
    replaces another's table."""
    entries = [(CASES, "folder"), (STUDY_FILE, "file"), (SUMMARY, "file"), (LOCK, "file")]
    entries += [(plot.filename, "file") for plot in study.schema.plots]
    for name, kind in entries:
        path = out / name
        if not (path.exists() or path.is_symlink()):
            continue
        found = ("a symbolic link that leads nowhere" if not path.exists() else "a folder" if path.is_dir()
                 else special_kind(path) or "a file")
        if found != ("a folder" if kind == "folder" else "a file"):
            raise ConfigError(f"output folder {out}: {name} is {found}, where the study keeps "
                              f"{'its results (a folder)' if kind == 'folder' else 'a file of its own'}; move it away")
    stored = out / STUDY_FILE
    if stored.is_file():
        try:
            other = yaml.safe_load(stored.read_text())
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise ConfigError(f"output folder {out}: {STUDY_FILE} cannot be read ({type(exc).__name__}); "
                              "move it away, or choose another folder (-o)") from None
        mine = study.schema.model_dump()
        other = other if isinstance(other, dict) else {}
        for key, what in (("name", "study"), ("base", "base config")):
            if other.get(key) != mine.get(key):
                raise ConfigError(f"output folder {out} holds another study ({STUDY_FILE}: {key} "
                                  f"{show_value(other.get(key))}, this one's {show_value(mine.get(key))}); "
                                  f"choose another folder (-o): a study never replaces another's table")


@contextlib.contextmanager
def folder_lock(out: Path):
    """Hold ``out/.lock`` (an advisory ``fcntl`` lock, released when this process ends, however it
    ends) while a study writes into ``out``; a second study on the same folder is refused at once."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    out.mkdir(parents=True, exist_ok=True)
    with open(out / LOCK, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            raise ConfigError(f"output folder {out} is in use by another study (pid {holder}); wait for it "
                              "to finish or choose another folder (-o)") from None
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def run_case(config: dict) -> dict:
    """Solve one case (in a worker); return its row fields and, if it produced one, its Result."""
    from ..api import run
    from ..progress import silenced

    start = time.perf_counter()
    try:
        with silenced():  # the study draws the one progress line
            result = run(config)
    except NoSteadyFlowError as exc:
        return {"status": "no_steady_flow", "error": str(exc), "wall_time_s": time.perf_counter() - start}
    except RheoflowError as exc:
        return {"status": "failed", "error": str(exc), "wall_time_s": time.perf_counter() - start}
    except Exception as exc:  # a bug in one case must not stop the others; keep where it happened
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return {"status": "failed", "error": f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:"
                f"{where.lineno})", "wall_time_s": time.perf_counter() - start}
    return {"result": result}


def _lost(message: str) -> dict:
    """The row of a case whose worker process died under it (executors retry it first)."""
    return {"status": "failed", "error": message, "wall_time_s": 0.0}


def result_row(result) -> dict:
    scalars = {k: v for k, v in result.diagnostics.items() if isinstance(v, (int, float, str, bool))}
    return {"status": "ok" if result.converged else "not_converged", "diagnostics": scalars,
            "converged": bool(result.converged), "iterations": int(result.iterations),
            "linear_solves": result.attrs.get("linear_solves", ""),
            "discretization": result.attrs.get("discretization", ""), "residual": result.residual,
            "wall_time_s": float(result.wall_time_s), "error": "" if result.converged else result.attrs.get("message", "")}


def run_study(study: Study, output: str | Path | None = None, scheduler: str | None = "config",
              workers: int | None = None, progress: bool | None = None, plots: bool = True) -> Path:
    """Run every unfinished case of ``study``; return the output folder.

    ``scheduler``/``workers`` override the study's ``executor`` block (``"config"``: keep it)."""

    ex = study.schema.executor
    scheduler = ex.scheduler if scheduler == "config" else scheduler
    workers = workers or ex.workers
    out = Path(output or study.schema.output or study.name)
    rows: list[dict] = []
    todo: list[Case] = []
    for case in study.cases:
        row = {"case": case.name, "hash": case.hash, "values": case.values, "file": "",
               "status": "not_run", "reused": False, "error": ""}
        path = out / CASES / case.filename
        if path.exists():
            existing = reusable(path, case)
            if existing.attrs.get("case_hash") == case.hash:
                row.update(result_row(existing), reused=True, file=f"{CASES}/{case.filename}")
            else:
                raise ConfigError(f"{path} exists but holds another config (case_hash "
                                  f"{existing.attrs.get('case_hash')!r}); move it away")
        else:
            todo.append(case)
        rows.append(row)
    check_folder(out, study)
    if scheduler is None and todo:  # local workers share this machine's memory (rheoflow.limits)
        check_parallel_fit(todo, min(workers, len(todo)))
    # connect (and fail on a dead scheduler) before writing anything
    with executor_for(scheduler, workers, ex.connect_timeout_s, ex.worker_timeout_s) as executor, folder_lock(out):
        (out / CASES).mkdir(parents=True, exist_ok=True)
        for folder in (out, out / CASES):  # what a study killed while writing left behind
            remove_stale(folder)
        write_text(out / STUDY_FILE, yaml.safe_dump(study.schema.model_dump(), sort_keys=False), overwrite=True)
        table = out / SUMMARY
        summary.write(table, rows, study.swept)
        bar = Progress(len(study.cases), executor.slots, enabled=progress, reused=len(study.cases) - len(todo),
                       failed=sum(r["status"] not in ("ok", "not_run") for r in rows),
                       pending=[case.name for case in todo])
        try:
            configs = [case.config.as_dict() for case in todo]
            for i, outcome in executor.imap_unordered(run_case, configs, lost=_lost):
                case = todo[i]
                row = rows[case.index]
                result = outcome.pop("result", None)
                if result is not None:
                    result.attrs.update({"study": study.name, "case_name": case.name, "case_hash": case.hash,
                                         "case_values": yaml.safe_dump(case.values, sort_keys=False)})
                    result.save(out / CASES / case.filename)
                    row.update(result_row(result), file=f"{CASES}/{case.filename}")
                else:
                    row.update(outcome)
                summary.write(table, rows, study.swept)
                bar.finished(row["status"] in ("ok",), case.name)
        finally:
            bar.close()
    if plots and study.schema.plots:
        from .plots import write_plots

        write_plots(study, out, rows)
    return out


def reusable(path: Path, case: Case):
    """The Result of a finished case's file, verified against its checksum (:mod:`rheoflow.checksum`)
    before it is reused: a damaged or edited file (a NaN put into it), or one without a checksum, is
    refused naming it (exit 2), never read back as ``ok``; moving it away runs the case again."""
    import warnings

    from ..errors import ResultFileError, UnverifiedResultWarning
    from ..result import Result

    again = f"move it away to run case {case.name} again"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UnverifiedResultWarning)  # refused below instead
            existing = Result.load(path)
    except ResultFileError as exc:
        raise ResultFileError(f"{exc}; {again}") from None
    if existing.attrs.get("checksum") != "verified":
        raise ConfigError(f"{path} carries no checksum (written before rheoflow sealed its results), so it "
                          f"cannot be verified for reuse; {again}")
    return existing


def check_parallel_fit(cases: list[Case], workers: int) -> None:
    """Refuse, before anything starts, ``workers`` local processes each running the largest of
    ``cases`` when together they need more memory than the machine has available."""
    from ..limits import estimate, machine_memory

    largest = max(cases, key=lambda c: estimate(c.config.cells()).bytes)
    need = estimate(largest.config.cells()).bytes * workers
    available, _ = machine_memory()
    if workers > 1 and available is not None and need > available:
        each = estimate(largest.config.cells()).describe()
        raise ConfigError(f"executor.workers: {workers} workers running case {largest.name} at once need "
                          f"{workers} x {each}, more than the {available / 1e9:.3g} GB available; use fewer "
                          "workers (--workers) or fewer cells")


def counts(out: Path) -> dict:
    rows = summary.read(Path(out) / SUMMARY)
    tally: dict = {}
    for row in rows:
        tally[row["status"]] = tally.get(row["status"], 0) + 1
    tally["reused"] = sum(bool(r["reused"]) for r in rows)
    return tally


def main_line(study: Study, out: Path) -> str:
    c = counts(out)
    parts = ", ".join(f"{v} {k}" for k, v in c.items() if v)
    return f"study {study.name}: {len(study.cases)} cases ({parts}); table {out / SUMMARY}"


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use `rheoflow study`")
