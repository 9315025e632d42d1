"""``rheoflow plot RESULT.h5``: the figure a result calls for, chosen from what the file holds.

- a time series (``/time``, transient runs): :func:`rheoflow.plot_transient.plot_time_series`;
- a 2-D cross-section with surface profiles (the heap): the velocity field with the yield surface
  (the stress criterion ``|tau| = tau_y``, or an exact answer's strain-rate support) and the flowing-thickness line, the free-surface velocity
  V_surf(y) and the flowing thickness h(y) across the channel, as in Jop, Forterre & Pouliquen,
  Nature 441, 727 (2006), Figs. 3-4;
- a 0-D answer (homogeneous simple shear): its point on the law's flow curve;
- a 1-D profile: u(z), with the exact profile where the result carries one.

To add a figure, append a ``(predicate, draw)`` pair to :data:`FIGURES`; the first whose predicate
accepts the result draws it. matplotlib is imported only here, on use (``pip install 'rheoflow[plot]'``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import check_output
from .errors import ConfigError
from .figures import pyplot, save, styled
from .quantities import label, short, value_text


def is_transient(result) -> bool:
    return bool(getattr(result, "time", None))


def is_cross_section(result) -> bool:
    return {"y", "z"} <= set(result.mesh) and "u" in result.fields and \
        {"y", "surface_velocity_profile", "flowing_thickness_profile"} <= set(result.profiles)


def is_profile(result) -> bool:
    return len(result.mesh) == 1 and "u" in result.fields and len(next(iter(result.mesh.values()))) > 1


def draw_transient(result, path):
    from .plot_transient import plot_time_series

    return plot_time_series(result, path)


@styled
def draw_cross_section(result, path):
    """Velocity field on a log colour scale with the yield surface, V_surf(y) and h(y) (paper Figs. 3-4).

    The creep below the yield surface decays over decades, so the colour scale is logarithmic over
    four decades below the maximum. The yield surface is the scene's flowing-thickness line (the
    stress criterion ``|tau| = tau_y(P)`` interpolated between cells, docs/physics.md section 4, or the
    strain-rate support of an exact answer: :func:`thickness_criterion` names which); a
    result without it gets the outline of its ``yielded`` cells, else a strain-rate threshold (the
    legend names which). V_surf(y) is drawn up to the walls, with the
    wall value of the boundary condition."""
    from matplotlib.colors import LogNorm

    plt = pyplot()
    d, prof, f = result.diagnostics, result.profiles, result.fields
    d_grain = result.config.get("material", {}).get("d", 1.0)
    y, z = result.mesh["y"] / d_grain, result.mesh["z"] / d_grain
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.0), gridspec_kw={"width_ratios": [1.5, 1, 1]})
    ax = axes[0]
    u = np.asarray(f["u"], float)
    top = float(np.nanmax(u))
    floor = top * 1e-4
    mesh = ax.pcolormesh(y, z, np.clip(u, floor, None).T, shading="nearest",
                         norm=LogNorm(vmin=floor, vmax=top))
    fig.colorbar(mesh, ax=ax, label=label("u", result.unit("/fields/u")), extend="min")
    top_z = d.get("domain_depth", result.mesh["z"].max()) / d_grain
    if "flowing_thickness_profile" in prof:  # the scene's own criterion (stress, or an exact answer's support)
        ax.plot(prof["y"] / d_grain, top_z - prof["flowing_thickness_profile"] / d_grain, "w-", lw=1.3,
                label=f"yield surface, {thickness_criterion(result)}")
    else:
        mask, criterion = yield_mask(result)
        if mask is not None and 0 < mask.mean() < 1:
            ax.contour(y, z, mask.T.astype(float), levels=[0.5], colors="w", linewidths=1.2)
            ax.plot([], [], "w-", lw=1.2, label=f"yield surface, {criterion}")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right", facecolor="0.35", labelcolor="w", frameon=True, framealpha=0.8)
    ax.grid(False)
    ax.set(xlabel=r"$y/d$", ylabel=r"$z/d$", aspect="equal",
           title=rf"$u(y, z)$ at $\theta$ = {value_text(d.get('theta_deg', float('nan')))} deg, "
                 rf"$Q^*$ = {value_text(d.get('Q_star', float('nan')))}")
    ax = axes[1]
    yw, vw = wall_profile(result, "y", prof["y"], prof["surface_velocity_profile"])
    ax.plot(yw / d_grain, vw, "k-")
    ax.set(xlabel=r"$y/d$", ylabel=label("surface_velocity", result.unit("/diagnostics/surface_velocity_profile")),
           title="free-surface velocity (no slip at the walls)")
    ax.set_ylim(bottom=0)
    ax.set_xlim(yw[0] / d_grain, yw[-1] / d_grain)
    ax = axes[2]
    ax.plot(prof["y"] / d_grain, prof["flowing_thickness_profile"] / d_grain, "k-")
    ax.set(xlabel=r"$y/d$", ylabel=r"flowing thickness $h/d$", title=f"flowing layer ({thickness_criterion(result)})")
    ax.set_ylim(bottom=0)
    ax.set_xlim(yw[0] / d_grain, yw[-1] / d_grain)
    return save(fig, path)


def thickness_criterion(result) -> str:
    """How the scene read its flowing thickness (the ``flowing_thickness_criterion`` diagnostic): the stress
    criterion of a regularised answer, or the strain-rate support of an exact one (docs/heap.md)."""
    said = str(result.diagnostics.get("flowing_thickness_criterion", ""))
    if said.startswith("strain-rate support"):
        return r"$\dot\gamma > 0$ (exact solve)"
    return r"$|\tau| = \tau_y(P)$"


def yield_mask(result):
    """Cells that flow, and how that was decided: the result's ``yielded`` field (stress criterion), else
    a strain rate above 1e-3 of its maximum."""
    f = result.fields
    if "yielded" in f:
        return np.asarray(f["yielded"], bool), r"$|\tau| = \tau_y$"
    if "shear_rate" in f:
        rate = np.asarray(f["shear_rate"], float)
        return rate > 1e-3 * np.nanmax(rate), r"$|\dot\gamma| = 10^{-3} \max|\dot\gamma|$"
    return None, ""


def wall_profile(result, axis, x, values):
    """``values`` at cell centres ``x`` along ``axis`` with each wall's own value added at its end (from
    the scene's boundary condition on ``u``: no slip, or a moving plate); a side that is not a wall
    (a free surface) keeps the end value. A half channel's symmetry plane stands for the mirrored wall."""
    from .config import load_config
    from .problem import Wall

    x, values = np.asarray(x, float), np.asarray(values, float)
    try:
        cfg = load_config(result.config)
        geometry = cfg.geometry.cls(cfg.geometry.params, cfg.material)
        problem = geometry.problem(cfg.build_rheology(), cfg.cells())
        index = [a.name for a in problem.axes].index(axis)
    except Exception:  # a scene that cannot be rebuilt here (a plugin not installed): no ends added
        return x, values
    faces = problem.axes[index].faces
    low, high = problem.boundaries.get(f"{axis}_min"), problem.boundaries.get(f"{axis}_max")
    far = faces[-1]
    if not isinstance(high, Wall) and getattr(geometry.params, "symmetry", False) and x[-1] > far:
        high, far = low, 2 * faces[-1] - faces[0]  # the whole channel of a mirrored half
    ends = [(faces[0], low)] if isinstance(low, Wall) and not callable(low.value) else []
    xs, vs = [p for p, _ in ends] + list(x), [w.value for _, w in ends] + list(values)
    if isinstance(high, Wall) and not callable(high.value):
        xs.append(far)
        vs.append(high.value)
    return np.array(xs, float), np.array(vs, float)


@styled
def draw_profile(result, path):
    """u along the one axis, with the exact profile where the result carries one."""
    plt = pyplot()
    axis = next(iter(result.mesh))
    z = result.mesh[axis]
    fig, ax = plt.subplots(figsize=(5, 4))
    z_walls, u = wall_profile(result, axis, z, result.u)
    ax.plot(u, z_walls, "k-", label="computed")
    if "u_exact" in result.profiles:
        ax.plot(result.profiles["u_exact"], z, "r--", label="exact")
    ax.set(xlabel=label("u", result.unit("/fields/u")), ylabel=label(axis, result.unit(f"/mesh/{axis}")),
           title=result.attrs.get("geometry_description", result.attrs.get("geometry", "")))
    ax.title.set_wrap(True)
    ax.legend()
    return save(fig, path)


@styled
def draw_point(result, path):
    """A 0-D answer (homogeneous simple shear): its point on the law's flow curve, mu(I) and tau(|gd|)."""
    from .config import load_config
    from .flowcurve import evaluate

    plt = pyplot()
    d = result.diagnostics
    law = load_config(result.config).build_rheology()
    rate, p = d["shear_rate"], d["pressure"]
    rates = np.geomspace(rate / 1e3, rate * 1e2, 200) if rate > 0 else np.geomspace(1e-3, 1e3, 200)
    curve = evaluate(law, p, rates, "shear_rate")
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, (xk, yk) in zip(axes, (("inertial_number", "friction"), ("shear_rate", "shear_stress"))):
        ax.plot(curve[xk], curve[yk], "k-", label=f"{result.attrs.get('rheology', 'law')} at P = {value_text(p)} Pa")
        if d[xk] > 0:
            ax.plot([d[xk]], [d[yk]], "o", color="C3", ms=7, label=f"this run: {short(xk)} = {value_text(d[xk])}, "
                                                                   f"{short(yk)} = {value_text(d[yk])}")
        else:  # static: below the yield stress, at zero rate, off a log axis; its level instead
            ax.axhline(d[yk], color="C3", ls="--", label=f"this run: static ({short(xk)} = 0), "
                                                         f"{short(yk)} = {value_text(d[yk])}")
        ax.set_xscale("log")
        ax.set(xlabel=label(xk, result.unit(f"/diagnostics/{xk}")), ylabel=label(yk, result.unit(f"/diagnostics/{yk}")))
        ax.legend(loc="upper left")
    fig.suptitle(f"homogeneous simple shear ({d.get('control', '')}-controlled): the answer on the flow curve")
    return save(fig, path)


def is_point(result) -> bool:
    return all(len(v) == 1 for v in result.mesh.values()) and {"shear_rate", "pressure"} <= set(result.diagnostics)


FIGURES = [(is_transient, draw_transient), (is_cross_section, draw_cross_section), (is_point, draw_point),
           (is_profile, draw_profile)]


def figure_for(result):
    """The drawing function of the first figure in :data:`FIGURES` that accepts ``result``, or None."""
    return next((draw for accepts, draw in FIGURES if accepts(result)), None)


def plot_result(source, output=None, overwrite=False) -> Path:
    """Draw the figure for a result file (or :class:`~rheoflow.result.Result`); returns the image path
    (default: the result's name with ``.png``)."""
    from .result import Result

    result = source if isinstance(source, Result) else Result.load(source)
    if output is None:
        if isinstance(source, Result):
            raise ConfigError("plot: give an output image path for an in-memory result")
        output = Path(source).with_suffix(".png")
    output = check_output(output, overwrite)
    draw = figure_for(result)
    if draw is not None:
        return draw(result, output)
    raise ConfigError(f"plot: no figure for this result (mesh axes {sorted(result.mesh)}, "
                      f"no time series, no surface profiles, no 1-D velocity profile)")
