"""``rheoflow`` command line: run, validate, list.

Exit codes are those of :mod:`rheoflow.errors` (0 ok, 1 internal error, 2 bad input, 3 no steady
solution, 4 not converged). Errors print one line each; ``--debug`` shows the traceback.
Only argparse is imported up front so that ``--help`` answers at once.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rheoflow", description="Continuum models of dense granular and "
                                "visco-plastic flows: pluggable rheologies, YAML in, HDF5 out.")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def config_args(q):
        q.add_argument("config", nargs="?", help="YAML config (omit for the built-in default: mu(I) "
                                                 "glass beads on a 25 deg incline)")
        q.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                       help="override a config key, e.g. --set geometry.theta_deg=24 (repeatable)")

    run = sub.add_parser("run", help="solve a config and write one HDF5 result")
    config_args(run)
    run.add_argument("-o", "--output", help="result file (default: output.path, else <config name>.h5)")
    run.add_argument("--overwrite", action="store_true", help="replace an existing result file")
    val = sub.add_parser("validate", help="print the fully resolved config, or its errors")
    config_args(val)
    sub.add_parser("list", help="list registered rheologies, geometries and solvers")
    fc = sub.add_parser("flowcurve", help="tabulate and plot laws' simple-shear flow curves mu(I) or tau(gd)")
    fc.add_argument("configs", nargs="*", help="YAML configs whose material and rheology to use")
    fc.add_argument("--law", dest="laws", action="append", default=[], help="a registered law with its "
                    "defaults (repeatable; mu_i if nothing is given)")
    fc.add_argument("--all", action="store_true", help="every registered law")
    fc.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a config key (material.* also applies to --law)")
    fc.add_argument("--variable", choices=["inertial_number", "shear_rate"], default="inertial_number")
    fc.add_argument("--min", type=float, help="smallest I (default 1e-4) or shear rate [1/s] (1e-2)")
    fc.add_argument("--max", type=float, help="largest I (default 1) or shear rate [1/s] (1e3)")
    fc.add_argument("--points", type=int, default=200, help="log-spaced points (default 200)")
    fc.add_argument("--pressure", type=float, default=100.0, help="confining pressure [Pa] (default 100)")
    fc.add_argument("-o", "--output", help="table: .h5/.hdf5 or .csv (without -o or --figure: print it)")
    fc.add_argument("--figure", help="figure file (.png, .pdf, .svg), e.g. mu(I) as in the paper's Fig. 1")
    fc.add_argument("--overwrite", action="store_true", help="replace an existing table")
    pl = sub.add_parser("plot", help="draw a result: heap cross-section and surface profiles, 1-D profile, "
                                     "or time series (needs matplotlib)")
    pl.add_argument("result", help="HDF5 result file")
    pl.add_argument("-o", "--output", help="image file (.png, .pdf, .svg; default: RESULT with .png)")
    pl.add_argument("--overwrite", action="store_true", help="replace an existing image")
    from .study.cli import add_parser as add_study  # argparse only: keeps --help instant
    add_study(sub)
    from .bench.cli import add_parser as add_bench
    add_bench(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return {"run": _run, "validate": _validate, "list": _list, "study": _study,
                "flowcurve": _flowcurve, "bench": _bench, "plot": _plot}[args.command](args)
    except KeyboardInterrupt:
        print("rheoflow: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # every error a user can act on is a RheoflowError
        from .errors import RheoflowError

        if args.debug:
            raise
        if isinstance(exc, RheoflowError):
            for line in str(exc).splitlines() or [type(exc).__name__]:
                print(f"rheoflow: error: {line}", file=sys.stderr)
            return exc.exit_code
        print(f"rheoflow: internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)",
              file=sys.stderr)
        return 1


def _run(args) -> int:
    from .api import run
    from .config import load_config
    from .errors import ConfigError, NotConvergedError

    cfg = load_config(args.config, args.overrides)
    out = Path(args.output or cfg.output.path or (Path(args.config).stem if args.config else "rheoflow") + ".h5")
    if out.exists() and not args.overwrite:
        raise ConfigError(f"output {out} exists; choose another path (-o) or pass --overwrite")
    result = run(cfg)
    result.save(out, overwrite=args.overwrite)
    print(result.summary())
    print(f"wrote {out}")
    if not result.converged:
        raise NotConvergedError(f"{result.attrs.get('message')}; the unconverged result is in {out}")
    return 0


def _validate(args) -> int:
    from .config import load_config

    print(load_config(args.config, args.overrides).to_yaml(), end="")
    return 0


def _plot(args) -> int:
    from .plot import plot_result

    print(f"wrote {plot_result(args.result, args.output, args.overwrite)}")
    return 0


def _flowcurve(args) -> int:
    from .flowcurve import run_cli

    return run_cli(args)


def _bench(args) -> int:
    from .bench.cli import main as bench_main

    return bench_main(args)


def _study(args) -> int:
    from .study.cli import main as study_main

    return study_main(args)


def _list(args) -> int:
    from .registry import REGISTRIES

    for kind, reg in REGISTRIES.items():
        print(f"{kind}:")
        for entry in reg.entries():
            try:
                doc = (reg.get(entry.name).__doc__ or "").strip().splitlines()[0]
            except Exception as exc:
                doc = f"FAILED TO LOAD: {exc}"
            print(f"  {entry.name:<18} {entry.package:<24} {doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
