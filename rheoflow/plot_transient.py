"""Figures of a transient result: the time series of every step and the snapshot profiles.

Three panels: the scene's observables (surface velocity, flow rate, ...) against time (each normalised by its final value, so
the approach to steady state reads off one axis), the step sizes the controller chose and the steady
residual (log scales), and for 1-D scenes the velocity profiles at the output times. Needs
matplotlib (``pip install 'rheoflow[plot]'``).

    python -m rheoflow.plot_transient result.h5 startup.png
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .figures import pyplot, save


def has_time_series(result) -> bool:
    return bool(getattr(result, "time", None))


def plot_time_series(result, path: str | Path) -> Path:
    """Write the figure of ``result`` (a transient :class:`~rheoflow.result.Result`) to ``path``."""
    if not has_time_series(result):
        raise ConfigError("this result has no time series (/time): run it with solver.backend: fipy_transient")
    plt = pyplot()
    series, snaps = result.time, result.snapshots
    profiles = "u" in snaps and np.ndim(snaps["u"]) == 2 and len(result.mesh) == 1
    fig, axes = plt.subplots(1, 3 if profiles else 2, figsize=(13 if profiles else 9, 3.8), constrained_layout=True)
    t = series["t"]
    ax = axes[0]
    drawn = []
    observed = [k for k in series if k not in ("t", "dt", "steady_residual", "newton_iterations")]
    # the scene's observables (surface velocity, flow rate, ...), dimensional ones first
    for key in sorted(observed, key=lambda k: (result.unit(f"/time/{k}") == "1", k)):
        final = series[key][-1]
        curve = series[key] / final if final else series[key]
        if any(np.allclose(curve, other, rtol=1e-12, atol=0.0) for other in drawn):
            continue  # the same curve as one drawn already (a scaled or renamed twin: Q* of Q)
        drawn.append(curve)
        unit = result.unit(f"/time/{key}")
        shown = f"{final:.4g} {unit}" if unit != "1" else f"{final:.4g}"
        ax.plot(t, curve, label=f"{key.replace('_', ' ')} / final ({shown})")
    ax.set(xlabel="t [s]", ylabel="relative to the final value", title="approach to steady state")
    ax.legend(fontsize="small")
    ax = axes[1]
    ax.loglog(t[1:], series["dt"][1:], ".", ms=3, label="step dt [s]")
    ax.loglog(t[1:], np.maximum(series["steady_residual"][1:], 1e-300), label="steady residual |R|/|R(0)|")
    ax.set(xlabel="t [s]", title=f"{result.attrs.get('scheme', '')}: {len(t) - 1} steps")
    ax.legend(fontsize="small")
    if profiles:
        ax = axes[2]
        (name, z), = result.mesh.items()
        for ts, u in zip(snaps["t"], snaps["u"]):
            ax.plot(u, z, label=f"t = {ts:.3g} s")
        ax.plot(result.u, z, "k--", lw=1, label=f"final, t = {t[-1]:.3g} s")
        ax.set(xlabel="u [m/s]", ylabel=f"{name} [m]", title="velocity profiles")
        ax.legend(fontsize="small")
    return save(fig, path, dpi=130)


def main(argv: list[str] | None = None) -> int:
    from .result import Result

    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m rheoflow.plot_transient RESULT.h5 FIGURE.png", file=sys.stderr)
        return 2
    try:
        print(f"wrote {plot_time_series(Result.load(argv[0]), argv[1])}")
    except ConfigError as exc:
        print(f"rheoflow: error: {exc}", file=sys.stderr)
        return exc.exit_code
    return 0


if __name__ == "__main__":
    sys.exit(main())
