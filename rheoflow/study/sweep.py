"""Expanding a study into cases, each validated and named before any runs.

The cases are the Cartesian product (in the order written) of the ``product`` lists and of the
zipped groups (each group one axis whose values step together). A case's config is the base with
its swept values assigned to their dotted keys, then the block of ``models`` for its rheology merged
in (deeply; the swept values win). Each case is validated as a run config; any error is reported
with the case it came from, and the whole study refuses to start.

A case is named readably from its swept values and by a hash of its resolved config
(:func:`config_hash`), so a re-run recognises a finished case by its file name alone, and a change of
any parameter, swept or not, gives a new name.
"""
from __future__ import annotations

import difflib
import hashlib
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..config import RheologySection, RunConfig, assign, load_config, read_yaml, show_key, show_value
from ..errors import ConfigError
from .schema import StudySchema

HASH_LENGTH = 10
MAX_CASES = 10_000
"""Cases a study may expand to unless ``--max-cases`` (``load_study(..., max_cases=)``) says otherwise."""
DEFAULT_MODEL = RheologySection.model_fields["model"].default


@dataclass(frozen=True)
class Case:
    """One run of a study: its swept values, its validated config, its name."""

    index: int
    values: dict  # dotted key -> value, in sweep order
    config: RunConfig
    hash: str

    @property
    def name(self) -> str:
        return f"{readable_name(self.values)}-{self.hash}"

    @property
    def filename(self) -> str:
        return f"{self.name}.h5"


def config_hash(config: RunConfig) -> str:
    """SHA-256 of the resolved config (every default filled in) minus ``output``, as canonical YAML."""
    resolved = config.as_dict()
    resolved.pop("output", None)
    text = yaml.safe_dump(resolved, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_LENGTH]


def readable_name(values: dict) -> str:
    """``model-mu_i_theta_deg-22.5``: the last part of each swept key and its value, file-name safe."""
    parts = []
    for key, value in values.items():
        shown = "x".join(str(v) for v in value) if isinstance(value, list) else str(value)
        parts.append(f"{key.rsplit('.', 1)[-1]}-{shown}")
    return re.sub(r"[^A-Za-z0-9._-]+", "_", "_".join(parts)) or "case"


def merge(base: dict, block: dict) -> dict:
    """``base`` with ``block`` merged in, recursively (``block`` wins)."""
    out = dict(base)
    for key, value in block.items():
        out[key] = merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def flat_keys(data: dict, prefix: str = "") -> list[str]:
    keys = []
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        keys.append(dotted)
        if isinstance(value, dict):
            keys.extend(flat_keys(value, dotted + "."))
    return keys


def base_config(study: StudySchema, folder: Path) -> dict:
    if isinstance(study.base, str):
        path = Path(study.base)
        return read_yaml(path if path.is_absolute() else folder / path)
    return dict(study.base)


def combinations(study: StudySchema):
    """Every case's swept values, as ``{dotted key: value}`` in sweep order, one at a time (a product
    of a million cases is never held whole)."""
    axes = [[{key: v} for v in values] for key, values in study.sweep.product.items()]
    for group in study.sweep.zip_groups():
        keys = list(group)
        axes.append([dict(zip(keys, row)) for row in zip(*(group[k] for k in keys))])
    return ({k: v for part in combo for k, v in part.items()} for combo in itertools.product(*axes))


def count(study: StudySchema) -> int:
    """The number of cases, from the lengths of the axes alone."""
    lengths = [len(v) for v in study.sweep.product.values()]
    lengths += [len(next(iter(g.values()))) for g in study.sweep.zip_groups()]
    return math.prod(lengths)


def expand(study: StudySchema, folder: Path = Path("."), max_cases: int = MAX_CASES) -> list[Case]:
    """Validate and name every case; raise one :class:`ConfigError` naming the first bad one, or
    saying how many cases there are when they are more than ``max_cases``."""
    n = count(study)
    if n > max_cases:
        raise ConfigError(f"sweep: {n:,} cases, more than --max-cases {max_cases:,}; sweep fewer values, or "
                          "raise the limit with --max-cases")
    base = base_config(study, folder)
    swept = [*study.sweep.product, *(k for g in study.sweep.zip_groups() for k in g)]
    repeated = sorted({k for k in swept if swept.count(k) > 1})
    if repeated:
        raise ConfigError(f"sweep: {', '.join(repeated)} swept more than once")
    try:
        known = flat_keys(load_config(base).as_dict())
    except ConfigError as exc:
        raise ConfigError("\n".join(f"base: {line}" for line in str(exc).splitlines())) from None
    cases, seen = [], {}
    for index, values in enumerate(combinations(study)):
        data = _deep(base)
        for key, value in values.items():
            assign(data, key, value, f"sweep key {show_key(key)}")
        rheology = data.get("rheology") if isinstance(data.get("rheology"), dict) else {}
        model = rheology.get("model", DEFAULT_MODEL)
        if isinstance(model, str) and model in study.models:  # any other value is validation's to refuse
            data = merge(data, study.models[model])
            for key, value in values.items():  # the swept value wins over the model block
                assign(data, key, value, f"sweep key {show_key(key)}")
        try:
            config = load_config(data)
        except ConfigError as exc:
            raise ConfigError(_case_error(exc, values, known)) from None
        case = Case(index, values, config, config_hash(config))
        if case.hash in seen:
            raise ConfigError(f"sweep: cases {_show(seen[case.hash].values)} and {_show(values)} resolve to the "
                              "same config (a swept key has no effect?)")
        seen[case.hash] = case
        cases.append(case)
    unused = sorted(set(study.models) - {c.config.rheology.name for c in cases})
    if unused:
        raise ConfigError(f"models: block for {', '.join(unused)} matches no case (rheology.model values: "
                          f"{', '.join(sorted({c.config.rheology.name for c in cases}))})")
    one_discretization_per_law(cases)
    return cases


def one_discretization_per_law(cases: list[Case]) -> None:
    """Refuse a sweep whose cases of one law and scene the solver would answer on two discretisations (an
    automatic choice that changes along the sweep: a grid sequence across the cells where
    ``solver.discretization: auto`` switches, a uniform and a graded grid): their differences would be
    the discretisations', not the swept parameter's. Cases of different laws or scenes may differ (each
    on its most accurate one)."""
    from ..errors import NoSteadyFlowError

    first: dict[tuple[str, str], tuple] = {}  # (law, scene) -> (its first case, that case's choice)
    for case in cases:
        cfg = case.config
        solver = cfg.solver.cls(cfg.solver.params)
        try:
            law = cfg.build_rheology()
            problem = cfg.geometry.cls(cfg.geometry.params, cfg.material).problem(law, cfg.cells())
        except NoSteadyFlowError:  # its row will say so; it is answered on no discretisation
            continue
        chosen = solver.discretization(problem)
        if chosen is None:
            continue
        seen = first.setdefault((cfg.rheology.name, cfg.geometry.name), (case, chosen))
        if seen[1][0] != chosen[0]:
            raise ConfigError(
                f"sweep: solver.discretization answers the {cfg.rheology.name} {cfg.geometry.name} cases "
                f"{_show(seen[0].values)} on "
                f"{seen[1][0]} ({seen[1][1]}) and {_show(case.values)} on {chosen[0]} ({chosen[1]}); a sweep "
                f"compares one discretisation per law and scene: set solver.discretization (fv or p1_dual) in "
                f"the base or the law's models block")


def _case_error(exc: ConfigError, values: dict, known: list[str]) -> str:
    lines = []
    for line in str(exc).splitlines():
        key, sep, reason = line.partition(": ")
        if sep and reason.partition(" (did you mean")[0] == "unknown key" and key in values:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            lines.append(f"sweep key {show_key(key)}: not a key of the run config{hint}")
        else:
            lines.append(f"case {_show(values)}: {line}" if values else line)
    return "\n".join(lines)


def _show(values: dict) -> str:
    return ", ".join(f"{show_key(k)}={_clip_value(v)}" for k, v in values.items()) or "(base)"


def _clip_value(value) -> str:
    text = str(value)
    return text if len(text) <= 80 and text.isprintable() else show_value(value)


def _deep(data):
    if isinstance(data, dict):
        return {k: _deep(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_deep(v) for v in data]
    return data
