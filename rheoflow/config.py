"""Run configuration: YAML in, validated in two steps, resolved config out.

Step one validates the run schema (``material``, ``rheology``, ``geometry``, ``solver``, ``output``);
step two validates each component section against the parameter model of the component it names
(``rheology.model``, ``geometry.kind``, ``solver.backend``), looked up in the registries. Unknown keys
are errors at both steps. The resolved config (every default filled in) is what each result records,
and it validates again to itself.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from . import registry
from .errors import ConfigError
from .rheology.regularization import Regularization, RegularizationConfig
from .schema import Material, StrictModel


class _Section(BaseModel):
    """A component section: its selector key plus the component's own parameters (checked in step two)."""

    model_config = ConfigDict(extra="allow", frozen=True)

    def extras(self) -> dict:
        return dict(self.__pydantic_extra__ or {})


class RheologySection(_Section):
    model: str = Field("mu_i", description="registered rheology name")
    regularization: RegularizationConfig = RegularizationConfig()


class GeometrySection(_Section):
    kind: str = Field("inclined_plane", description="registered geometry name")


class SolverSection(_Section):
    backend: str = Field("fipy", description="registered solver name")


class OutputSection(StrictModel):
    path: str | None = Field(None, description="result file; default <config name>.h5 in the working folder")


class RunSchema(StrictModel):
    material: Material = Material()
    rheology: RheologySection = RheologySection()
    geometry: GeometrySection = GeometrySection()
    solver: SolverSection = SolverSection()
    output: OutputSection = OutputSection()


@dataclass(frozen=True)
class Component:
    name: str
    cls: type
    params: BaseModel


@dataclass(frozen=True)
class RunConfig:
    """A validated run: the material, the three components with their parameters, the output."""

    material: Material
    rheology: Component
    regularization: RegularizationConfig
    geometry: Component
    solver: Component
    output: OutputSection
    source: str | None = None  # the file it came from, if any

    def as_dict(self) -> dict:
        solver = self.solver.params.model_dump()
        if "cells" in solver and solver["cells"] is None:
            default = list(getattr(self.geometry.cls, "default_cells", ()))
            solver["cells"] = default[0] if len(default) == 1 else default
        return {
            "material": self.material.model_dump(),
            "rheology": {"model": self.rheology.name, **self.rheology.params.model_dump(),
                         "regularization": self.regularization.model_dump()},
            "geometry": {"kind": self.geometry.name, **self.geometry.params.model_dump()},
            "solver": {"backend": self.solver.name, **solver},
            "output": self.output.model_dump(),
        }

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.as_dict(), sort_keys=False)

    def build_rheology(self):
        law = self.rheology.cls(self.rheology.params, self.material, Regularization("none", 0.0))
        if law.needs_regularization:
            reg = self.regularization
            law = self.rheology.cls(self.rheology.params, self.material,
                                    Regularization(reg.kind, reg.scale * self.material.shear_rate_scale))
        return law

    def cells(self) -> tuple[int, ...]:
        cells = getattr(self.solver.params, "cells", None)
        if cells is None:
            return tuple(getattr(self.geometry.cls, "default_cells", ()))
        return (cells,) if isinstance(cells, int) else tuple(cells)


# -- reading -------------------------------------------------------------------------------------

def read_yaml(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {path} not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: malformed YAML{where}: {problem}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of sections, got {type(data).__name__}")
    return data


def apply_overrides(data: dict, overrides: list[str] | None) -> dict:
    """``KEY.PATH=VALUE`` assignments; VALUE is read as YAML (``24``, ``[36, 80]``, ``newton``)."""
    data = _deepcopy(data)
    for item in overrides or []:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. geometry.theta_deg=24")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        assign(data, key.strip(), value, f"--set {item!r}")
    return data


def assign(data: dict, key: str, value, what: str) -> None:
    """Set the dotted ``key`` in a nested mapping, creating sections on the way; ``what`` names the
    assignment in the error raised when a section on the path is a value."""
    parts = key.split(".")
    node = data
    for depth, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{what}: {'.'.join(parts[:depth + 1])} is a value, not a section")
        node = child
    node[parts[-1]] = value


def load_config(source: str | Path | Mapping | None = None, overrides: list[str] | None = None) -> RunConfig:
    """Validate a config given as a YAML path, a mapping, or nothing (every default)."""
    path = None
    if source is None:
        data = {}
    elif isinstance(source, Mapping):
        data = dict(source)
    else:
        path = str(source)
        data = read_yaml(source)
    return validate(apply_overrides(data, overrides), source=path)


def validate(data: dict, source: str | None = None) -> RunConfig:
    try:
        run = RunSchema.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_errors(exc)) from None
    raw_rheology = data.get("rheology") or {}
    rheology = _component("rheology", "model", run.rheology)
    geometry = _component("geometry", "kind", run.geometry)
    solver = _component("solver", "backend", run.solver)
    regularization = run.rheology.regularization
    if not getattr(rheology.cls, "needs_regularization", True):
        given = raw_rheology.get("regularization") if isinstance(raw_rheology, dict) else None
        if given and given.get("kind", "bercovier_engelman") != "none":
            raise ConfigError(f"rheology.regularization: {rheology.name} has no yield stress and needs no "
                              "regularisation; remove the key or set kind: none")
        regularization = RegularizationConfig(kind="none")
    return RunConfig(run.material, rheology, regularization, geometry, solver, run.output, source)


def _component(section: str, selector: str, value: _Section) -> Component:
    name = getattr(value, selector)
    try:
        cls = registry.REGISTRIES[section].get(name)
    except ConfigError as exc:
        raise ConfigError(f"{section}.{selector}: {exc}") from None
    try:
        params = cls.Params.model_validate(value.extras())
    except ValidationError as exc:
        raise ConfigError(format_errors(exc, (section,))) from None
    return Component(name, cls, params)


def format_errors(exc: ValidationError, prefix: tuple = ()) -> str:
    """One line per offending key: ``key.path: reason (got value)``. The branches of a union
    (``int | list[int]``) report under the key itself, their reasons joined by "or"."""
    reasons: dict[str, list[str]] = {}
    for err in exc.errors(include_url=False):
        loc = ".".join(str(p) for p in (*prefix, *err["loc"]) if not _is_type_tag(p)) or "config"
        if err["type"] == "extra_forbidden":
            reason = "unknown key"
        else:
            got = err.get("input")
            shown = "" if err["type"] == "missing" or isinstance(got, (dict, list)) else f" (got {got!r})"
            reason = err["msg"].removeprefix("Value error, ") + shown
        if reason not in reasons.setdefault(loc, []):
            reasons[loc].append(reason)
    return "\n".join(f"{loc}: {' or '.join(why)}" for loc, why in reasons.items())


def _is_type_tag(part) -> bool:
    """pydantic names union branches in an error's location (``int``, ``list[int]``,
    ``function-after[...]``); config keys are identifiers and never these."""
    return isinstance(part, str) and (part in _TYPE_TAGS or any(c in part for c in "[-"))


_TYPE_TAGS = {"int", "float", "str", "bool", "list", "dict", "none", "tuple"}


def _deepcopy(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _deepcopy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_deepcopy(v) for v in data]
    return data
