"""A study's output folder read back (``rheoflow.load_study``; the ``interop`` extra: pandas, xarray).

:func:`load_study` gives a :class:`StudyResults`: ``table``, a :class:`pandas.DataFrame` with one row
per case, and ``dataset``, every case's result stacked along the swept dimensions (a sweep is a product
of its ``product`` keys and its zipped groups, each one dimension; docs/studies.md). Not to be confused
with :func:`rheoflow.study.load_study`, which reads a study *file* before it runs.

It sits above :mod:`rheoflow.result` (it loads each case's file) and :mod:`rheoflow.display` (its
reprs); neither imports it (docs/architecture.md, "Who may import whom").
"""
from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np

from ..display import study_html, study_text
from ..errors import ConfigError
from ..interop import require
from ..result import Result
from .summary import SUMMARY_COLUMNS


class StudyResults:
    """A study's output folder, read back: :attr:`table` (one row per case, pandas) and :attr:`dataset`
    (the results along the swept dimensions, xarray). Built by :func:`load_study`."""

    def __init__(self, folder: Path, schema, combos: list[dict], table):
        self.folder = folder
        self.schema = schema
        self.name = schema.name or folder.name
        self.combos = combos
        self.table = table

    @property
    def swept(self) -> list[str]:
        return list(self.combos[0]) if self.combos else []

    @property
    def sweep_dims(self) -> list[tuple[str, dict]]:
        """Each dimension of the sweep, in order: its name (a ``product`` key, or the first key of a zipped
        group) and ``{key: values}`` of the keys along it."""
        sweep = self.schema.sweep
        return [(key, {key: values}) for key, values in sweep.product.items()] + \
            [(next(iter(g)), dict(g)) for g in sweep.zip_groups()]

    def result(self, case: str):
        """The :class:`~rheoflow.result.Result` of one case (its name, the ``table`` index)."""
        if case not in self.table.index:
            raise ConfigError(f"study {self.name}: no case {case!r} (cases: the table's index)")
        file = self.table.loc[case, "file"]
        if not isinstance(file, str) or not file:
            raise ConfigError(f"study {self.name}: case {case} has no result ({self.table.loc[case, 'status']})")
        return Result.load(self.folder / file)

    @cached_property
    def dataset(self):
        """Every case's fields and scalar diagnostics stacked along the swept dimensions (missing cases
        NaN); fields only where every case has the same grid, else left out (``attrs["fields"]`` says so)."""
        return _stack(self, require("xarray"))

    def __repr__(self) -> str:
        return study_text(self)

    def _repr_html_(self) -> str:
        return study_html(self)


def load_study(folder) -> StudyResults:
    """Read a study's output folder (``study.yaml``, ``summary.csv``, ``cases/*.h5``) back."""
    pd = require("pandas")
    import yaml

    from ..config import format_errors, load_yaml_text
    from .schema import StudySchema
    from .sweep import combinations

    folder = Path(folder)
    if folder.is_file():
        raise ConfigError(f"load_study: {folder} is a file; give a study's output folder (it holds study.yaml "
                          "and summary.csv; run a study file with rheoflow study)")
    for name in ("study.yaml", "summary.csv"):
        if not (folder / name).is_file():
            raise ConfigError(f"load_study: {folder / name} not found; is {folder} a study's output folder?")
    from pydantic import ValidationError

    try:
        schema = StudySchema.model_validate(load_yaml_text((folder / "study.yaml").read_text()))
    except ValidationError as exc:
        raise ConfigError(format_errors(exc, ("study.yaml",))) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"load_study: {folder / 'study.yaml'} does not parse: {exc}") from None
    combos = list(combinations(schema))  # a finished study: its cases fit (the sweep counted them)
    table = pd.read_csv(folder / "summary.csv")  # empty cells: NaN in number columns ...
    for column in ("file", "error"):  # ... and "" in the text ones
        if column in table:
            table[column] = table[column].astype(object).fillna("").astype(str)
    if len(table) != len(combos):
        raise ConfigError(f"load_study: {folder / 'summary.csv'} has {len(table)} rows, the sweep in study.yaml "
                          f"{len(combos)} cases; the folder is incomplete")
    for key in (combos[0] if combos else {}):  # the exact swept values (lists as tuples), not their CSV text
        table[key] = [_hashable(c[key]) for c in combos]
    table = table.set_index("case")
    return StudyResults(folder, schema, combos, table)


def _hashable(value):
    return tuple(_hashable(v) for v in value) if isinstance(value, list) else value


def _label(value):
    return "x".join(str(v) for v in value) if isinstance(value, (list, tuple)) else value


def _stack(study: StudyResults, xr):
    dims = study.sweep_dims
    shape = tuple(len(group[name]) for name, group in dims)
    datasets = []
    for case, row in study.table.iterrows():
        file = row["file"]
        datasets.append(Result.load(study.folder / file).to_xarray() if isinstance(file, str) and file else None)
    present = [d for d in datasets if d is not None]
    grids = {tuple((name, tuple(np.asarray(c.values).tolist())) for name, c in d.coords.items()) for d in present}
    same_grid = len(grids) <= 1
    names = {}
    for d in present:
        for name, v in d.data_vars.items():
            if same_grid or v.ndim == 0:
                names.setdefault(name, v)
    sweep_names = [name for name, _ in dims]
    data = {}
    for name, template in names.items():
        numeric = np.issubdtype(template.dtype, np.number) or template.dtype == bool
        full = np.full(shape + template.shape, np.nan if numeric else None, dtype=float if numeric else object)
        for i, d in enumerate(datasets):
            if d is not None and name in d and d[name].shape == template.shape:
                full[np.unravel_index(i, shape)] = d[name].values
        data[name] = xr.Variable((*sweep_names, *template.dims), full, dict(template.attrs))
    for column in ("status",) + SUMMARY_COLUMNS[1:]:
        values = study.table[column].to_numpy()
        numeric = column != "status"
        data[column] = xr.Variable(sweep_names, np.asarray(values, float if numeric else object).reshape(shape))
    coords = {}
    for name, group in dims:
        for key, values in group.items():
            coords[key] = ((name,), np.asarray([_label(v) for v in values]))
    coords["case"] = (tuple(sweep_names), study.table.index.to_numpy().reshape(shape))
    if same_grid and present:
        coords.update({name: c.variable for name, c in present[0].coords.items()})
    attrs = {"study": study.name, "description": study.schema.description, "folder": str(study.folder),
             "fields": "stacked" if same_grid else "left out: the cases differ in grid (see .result(case))"}
    return xr.Dataset(data, coords=coords, attrs=attrs)

