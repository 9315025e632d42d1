"""``rheoflow study STUDY.yaml``: the command-line face of :mod:`rheoflow.study`.

Exit 0 once every case has been tried, whatever their outcome: ``summary.csv`` is the record (a sweep
that crosses the critical slope has ``no_steady_flow`` cases by design); a ``failed`` case is also
printed on stderr. Exit 2 for a bad study file (or a run config given instead), an output folder that
cannot be written, or an unreachable scheduler, before anything runs."""
from __future__ import annotations

import sys


def add_parser(sub) -> None:
    q = sub.add_parser("study", help="run a study: a config swept over keys, one HDF5 per case, summary.csv")
    q.add_argument("study", help="study YAML (see docs/studies.md)")
    q.add_argument("-o", "--output", help="output folder (default: the study's output key, else its name)")
    q.add_argument("--scheduler", default="config", metavar="ADDRESS",
                   help="Dask scheduler tcp://HOST:PORT, or 'local' to start a LocalCluster "
                        "(default: the study's executor.scheduler, else local processes)")
    q.add_argument("--workers", type=int, help="local worker processes (default: executor.workers, 2)")
    q.add_argument("--no-plots", action="store_true", help="skip the comparison PNGs")
    q.add_argument("--dry-run", action="store_true", help="validate and list the cases, run nothing")
    q.add_argument("--max-cases", type=int, default=10_000, metavar="N",
                   help="refuse a sweep of more than N cases, before validating any (default 10000)")


def main(args) -> int:
    from pathlib import Path

    from ..atomic import check_output_folder
    from ..config import read_yaml
    from ..errors import ConfigError
    from . import summary
    from .runner import SUMMARY, load_study, main_line, run_study
    from .schema import file_kind

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: need at least 1")
    if file_kind(read_yaml(args.study)) == "run":
        raise ConfigError(f"{args.study} is a run config: use rheoflow run {args.study}")
    study = load_study(args.study, args.max_cases, on_count=_announce)
    if args.dry_run:
        for case in study.cases:
            print(case.name)
        print(f"study {study.name}: {len(study.cases)} cases, all valid")
        return 0
    check_output_folder(Path(args.output or study.schema.output or study.name))  # run_study's default
    out = run_study(study, args.output, scheduler=args.scheduler, workers=args.workers, plots=not args.no_plots)
    for row in summary.read(out / SUMMARY):
        if row["status"] == "failed":
            print(f"rheoflow: case {row['case']} failed: {row['error']}", file=sys.stderr)
    print(main_line(study, out))
    return 0


def _announce(name: str, n: int) -> None:
    """A large sweep says how many cases it has at once, before it validates them (stderr)."""
    if n > 100:
        print(f"study {name}: {n:,} cases; validating them", file=sys.stderr)
