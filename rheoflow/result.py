"""A solved run and its self-describing HDF5 file.

Layout (public contract, docs/results.md):

- root attributes: ``rheoflow_version``, ``rheology``, ``geometry``, ``solver``, ``converged``,
  ``iterations``, ``wall_time_s``, ``config`` (the resolved YAML), and the solver's settings
  (``strategy``, ``rtol``, ``linear_solver``, ``regularization``, ...);
- ``/mesh/<axis>``: cell-centre coordinates [m] (``z``, and ``y`` for 2-D scenes, ``r`` for cylindrical);
- ``/fields/<name>``: cell fields indexed [i_y, i_z], each with a ``units`` attribute;
- ``/diagnostics``: scalar diagnostics as attributes, profiles as datasets (with ``units``); the units of
  the scalars in the group attribute ``attribute_units`` (a YAML mapping);
- ``/convergence/residual_history``: relative residual after each nonlinear iteration.
- transient runs only: ``/time/<name>`` one value per accepted step (``t``, ``dt``, ``surface_velocity``,
  ``flow_rate``, ...) on an extensible axis (``maxshape=(None,)``); ``/snapshots/t`` the output times and
  ``/snapshots/<field>`` the fields there, indexed [i_time, i_y, i_z].

Every dataset carries a ``units`` attribute; :attr:`Result.units` maps dataset paths
(``/fields/u``, ``/time/flow_rate``, ``/diagnostics/u_exact``) to them, one unit per path.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np
import yaml

from .atomic import write_bytes
from .dimensions import annotate

if TYPE_CHECKING:  # pragma: no cover
    import xarray

FIELD_UNITS = {
    "u": "m/s", "pressure": "Pa", "shear_rate": "1/s", "inertial_number": "1", "friction": "1",
    "viscosity": "Pa s", "shear_stress": "Pa", "yielded": "1", "ill_posed": "1",
}


@dataclass(repr=False)
class Result:
    """Everything a run produced, as stored in its HDF5 file (docs/results.md).

    Attributes
    ----------
    mesh : dict of str to ndarray
        Cell-centre coordinates [m] per axis (``z``; ``y``, ``z``; ``r``, ``z``), in index order.
    fields : dict of str to ndarray
        Cell fields indexed like the mesh ([i_y, i_z]); units in :attr:`units`.
    converged : bool
        Whether the solver reached its tolerance (an unconverged result is still a result: check it).
    iterations : int
        Nonlinear iterations.
    residual_history : ndarray
        Relative residual after each nonlinear iteration.
    attrs : dict
        The root attributes: components, settings, the resolved ``config`` YAML, ``dimensions``.
    diagnostics : dict
        The scalars of ``/diagnostics`` (the scene's observables and more).
    profiles : dict of str to ndarray
        The datasets of ``/diagnostics`` (``u_exact``, the heap's surface profiles).
    units : dict of str to str
        Units by dataset path (``/fields/u`` -> ``m/s``); :meth:`unit` answers for any path.
    wall_time_s : float
        Cost of the run.
    time, snapshots : dict of str to ndarray
        Transient runs: one value per step (``t``, ``flow_rate``, ...), and the fields at ``snapshots["t"]``.
    faces : dict of str to ndarray
        Cell faces [m] per axis, where known.
    """

    mesh: dict[str, np.ndarray]
    fields: dict[str, np.ndarray]
    converged: bool
    iterations: int
    residual_history: np.ndarray
    attrs: dict = field(default_factory=dict)
    diagnostics: dict = field(default_factory=dict)
    profiles: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    wall_time_s: float = 0.0
    time: dict[str, np.ndarray] = field(default_factory=dict)  # transient: one value per step
    snapshots: dict[str, np.ndarray] = field(default_factory=dict)  # transient: "t" and fields
    faces: dict[str, np.ndarray] = field(default_factory=dict)  # cell faces [m] per mesh axis, where known

    @property
    def dims(self) -> tuple[str, ...]:
        """The named dimensions of the fields (the problem's axes: ``("z",)``, ``("y", "z")``, ``("r", "z")``);
        ``()`` for a 0-D answer (homogeneous shear, stored on a one-cell mesh). Root attribute ``dimensions``."""
        spec = self.attrs.get("dimensions")
        if spec is None:  # files from before the attribute: a 0-D answer says so in its reduction
            return () if str(self.attrs.get("reduction", "")).startswith("0-D") else tuple(self.mesh)
        return tuple(str(spec).split())

    def to_xarray(self, group: str = "fields") -> xarray.Dataset:
        """This result as an :class:`xarray.Dataset` (needs the ``interop`` extra).

        Parameters
        ----------
        group : {"fields", "time", "snapshots", "diagnostics"}
            ``"fields"``: the cell fields over the named dimensions :attr:`dims`, with their coordinates,
            the scalar diagnostics as 0-d variables, the root attributes as attributes; ``"time"``: the
            time series over ``t``; ``"snapshots"``: the fields over ``(t, *dims)``; ``"diagnostics"``:
            the profiles and scalars. Every variable has ``units`` and ``long_name`` attributes.

        Returns
        -------
        xarray.Dataset
        """
        from .interop import result_dataset

        return result_dataset(self, group)

    def plot(self):
        """The figure ``rheoflow plot`` draws of this result (the scene's own, a time series, a profile),
        as a :class:`matplotlib.figure.Figure`: shown inline as a notebook cell's value, or
        ``.savefig(path)``. Needs the ``plot`` extra; a ConfigError where no figure fits the result."""
        from .plot import result_figure

        return result_figure(self)

    def __repr__(self) -> str:
        from .display import result_text

        return result_text(self)

    def _repr_html_(self) -> str:
        from .display import result_html

        return result_html(self)

    @property
    def residual(self) -> float:
        return float(self.residual_history[-1]) if len(self.residual_history) else float("nan")

    @property
    def config(self) -> dict:
        from .config import load_yaml_text  # the guarded loader: a result file may come from anywhere

        return load_yaml_text(self.attrs.get("config", "{}"))

    @property
    def u(self) -> np.ndarray:
        return self.fields["u"]

    @property
    def warnings(self) -> list[str]:
        """What the run warns of (root attribute ``warnings``, a list of strings; absent when none)."""
        return list(self.attrs.get("warnings", []))

    def warn(self, message: str) -> None:
        """Record a warning (one line): the one mechanism every part of a run appends to; the CLI
        prints each as ``rheoflow: warning: ...``."""
        self.attrs["warnings"] = [*self.warnings, str(message)]

    # -- HDF5 -------------------------------------------------------------------------------------

    def unit(self, path: str) -> str:
        """Units of the dataset at ``path`` (``/fields/u``, ``/time/t``); ``"1"`` where none is recorded."""
        if path.startswith("/mesh/"):
            return self.units.get(path, "m")
        if path == "/snapshots/t":
            return self.units.get(path, "s")
        if path.startswith("/fields/") or path.startswith("/snapshots/"):  # a snapshot is a field at a time
            name = path.rsplit("/", 1)[-1]
            return self.units.get(path, self.units.get(f"/fields/{name}", FIELD_UNITS.get(name, "1")))
        return self.units.get(path, "1")

    def save(self, path: str | os.PathLike, overwrite: bool = False) -> Path:
        """Write the HDF5 file (docs/results.md) atomically (:func:`rheoflow.atomic.atomic_write`).

        Parameters
        ----------
        path : str or path
            The file to write; missing folders are made.
        overwrite : bool
            Replace an existing file (otherwise a :class:`~rheoflow.errors.ConfigError`, file kept).

        Returns
        -------
        Path
            The path written.
        """
        return write_bytes(path, self.file_image(), overwrite)

    def file_image(self) -> bytes:
        """The HDF5 file's bytes, built in memory (h5py's ``core`` driver, no backing store) and only then
        written (:func:`rheoflow.atomic.write_bytes`): a full disk or a file-size limit is then one
        ``OSError`` of a plain write, reported in one line, not HDF5 failing inside its library (with
        ``ulimit -f 100`` that was 24 HDF5 tracebacks and a segfault). The image carries its checksum in
        its user block (:func:`rheoflow.checksum.seal`), which every load verifies first."""
        from .checksum import USERBLOCK, seal

        with h5py.File(f"rheoflow-result-{id(self)}.h5", "w", driver="core", backing_store=False,
                       userblock_size=USERBLOCK) as f:
            self._write(f)
            f.flush()
            return seal(f.id.get_file_image())

    def _write(self, f) -> None:
        """Fill the open HDF5 file ``f`` with this result (docs/results.md)."""
        for key, value in self.attrs.items():
            f.attrs[key] = _attr(value)
        f.attrs["converged"] = bool(self.converged)
        f.attrs["iterations"] = int(self.iterations)
        f.attrs["wall_time_s"] = float(self.wall_time_s)
        groups = (("mesh", self.mesh, {}), ("fields", self.fields, {}), ("diagnostics", self.profiles, {}),
                  ("time", self.time, {"maxshape": (None,), "chunks": True}), ("snapshots", self.snapshots, {}))
        for group, data, options in groups:
            if not data and group in ("time", "snapshots"):
                continue
            g = f.create_group(group)
            for name, values in data.items():
                ds = g.create_dataset(name, data=np.asarray(values), **options)
                ds.attrs["units"] = self.unit(f"/{group}/{name}")
        diag = f["diagnostics"]
        for key, value in self.diagnostics.items():
            diag.attrs[key] = _attr(value)
        scalar_units = {k: self.units[f"/diagnostics/{k}"] for k in self.diagnostics
                        if f"/diagnostics/{k}" in self.units}
        if scalar_units:
            diag.attrs["attribute_units"] = yaml.safe_dump(scalar_units, sort_keys=False)
        conv = f.create_group("convergence")
        conv.create_dataset("residual_history", data=np.asarray(self.residual_history, float))
        conv["residual_history"].attrs["units"] = "1"
        annotate(f, self)  # the netCDF-4 view: named dimensions, coordinates, long names

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Result":
        """Rebuild a Result from its file alone; :class:`~rheoflow.errors.ResultFileError` (exit 2) names
        what is missing or damaged in a file that is not a complete result (:mod:`rheoflow.result_reader`)."""
        from .result_reader import read

        return read(cls, path)

    # -- text ---------------------------------------------------------------------------------------

    def headline(self) -> list[tuple[str, str, str]]:
        """``(key, label, hint)`` of the scalar diagnostics the scene named as its answers (root attributes
        ``headline`` and ``headline_hints``, written by ``drivers.finish``; ``Geometry.headline``)."""
        from .config import load_yaml_text  # the guarded loader: a result file may come from anywhere

        rows, hints = (load_yaml_text(str(self.attrs.get(k) or "{}")) for k in ("headline", "headline_hints"))
        return [(k, str(label), str(hints.get(k, ""))) for k, label in rows.items()
                if isinstance(self.diagnostics.get(k), (int, float, np.number))]

    def undefined(self) -> dict[str, str]:
        """The diagnostics and time series that do not exist in this answer (NaN there), each with why
        (root attribute ``undefined``, written by ``drivers.finish``; docs/results.md, "Undefined values")."""
        from .config import load_yaml_text  # the guarded loader: a result file may come from anywhere

        return {str(k): str(v) for k, v in (load_yaml_text(str(self.attrs.get("undefined") or "{}")) or {}).items()}

    def summary(self) -> str:
        """The full text report ``rheoflow run`` prints (``repr`` is the short one)."""
        from .display import solver_text

        a, d = self.attrs, self.diagnostics
        grid = " x ".join(str(len(v)) for v in self.mesh.values())
        rows = [
            ("model", a.get("rheology_description", a.get("rheology"))),
            ("scene", a.get("geometry_description", a.get("geometry"))),
            ("grid", f"{grid} cells ({a.get('reduction', '')})"),
            ("solver", f"{solver_text(a)}; regularisation {a.get('regularization')}"),
            ("converged", f"{self.converged} after {self.iterations} iterations, {a.get('linear_solves', '?')} "
                          f"linear solves, relative residual {self.residual:.2e} ({a.get('message', '')})"
             if a.get("solver") != "analytic" else f"{self.converged}: analytic, no solve; {a.get('method', 'exact')}"),
        ]
        if self.time:  # transient runs
            steady = "steady state reached" if a.get("steady_state_reached") else "no steady state"
            rows.append(("time", f"{a.get('steps')} steps ({a.get('rejected_steps_error', 0)} rejected), dt "
                                 f"{a.get('dt_min', float('nan')):.2e} .. {a.get('dt_max', float('nan')):.2e} s; "
                                 f"t = {a.get('t_final', float('nan')):.6g} s, {steady}"))
        undefined = self.undefined()
        for key, label, hint in self.headline():
            unit = self.unit(f"/diagnostics/{key}")
            value = (f"undefined: {undefined[key]}" if key in undefined
                     else f"{d[key]:.6g} {'' if unit == '1' else unit}".rstrip())
            rows.append((label, value + (f"  {hint}" if hint else "")))
        for key, label, unit in (("l2_error", "L2 error vs exact", ""),  # the accuracy of any answer
                                 ("regularization_error", "regularisation error", "(estimated, relative)")):
            if key in d:
                unknown = key == "regularization_error" and np.isnan(d[key])  # the warnings say why
                rows.append((label, "not estimated (see the warnings)" if unknown else f"{d[key]:.6g} {unit}".rstrip()))
        rows += [("note", note) for note in (d.get("notes") or "").split("; ") if note]
        rows += [("undefined", f"{key}: {why}") for key, why in undefined.items()]
        rows.append(("wall time", f"{self.wall_time_s:.3f} s"))
        width = max(len(label) for label, _ in rows)
        return "\n".join(f"{label:<{width}}  {text}" for label, text in rows)


def _attr(value):
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return np.array(value, dtype=h5py.string_dtype())
    if isinstance(value, dict):
        return yaml.safe_dump(value, sort_keys=False)
    if value is None:
        return "none"
    return value


load = Result.load
