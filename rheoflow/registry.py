"""Component registries fed by Python entry points.

Three groups, ``rheoflow.rheologies``, ``rheoflow.geometries`` and ``rheoflow.solvers``, hold every
component; the built-ins register in rheoflow's own pyproject.toml exactly as a plugin package does.
Reading the names never imports a component; :meth:`Registry.get` imports one on first use, so a
plugin that fails to import breaks only itself.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass
from functools import cached_property
from importlib.metadata import EntryPoint, entry_points

from .errors import PluginError


@dataclass(frozen=True)
class Entry:
    name: str
    target: str  # "module:attribute"
    package: str  # the distribution that registered it

    def load(self):
        return EntryPoint(self.name, self.target, "").load()


class Registry:
    """Named components of one kind (``rheology``, ``geometry`` or ``solver``)."""

    def __init__(self, kind: str, group: str):
        self.kind = kind
        self.group = group
        self._loaded: dict[str, type] = {}

    @cached_property
    def _entries(self) -> dict[str, list[Entry]]:
        found: dict[str, list[Entry]] = {}
        for ep in entry_points(group=self.group):
            entry = Entry(ep.name, ep.value, ep.dist.name if ep.dist else "?")
            same = found.setdefault(ep.name, [])
            if entry not in same:  # one distribution seen on two sys.path entries is not a clash
                same.append(entry)
        return found

    def refresh(self) -> None:
        """Forget what was read, e.g. after installing a plugin in the running interpreter."""
        self.__dict__.pop("_entries", None)
        self._loaded.clear()

    def names(self) -> list[str]:
        return sorted(self._entries)

    def entries(self) -> list[Entry]:
        return [e for name in self.names() for e in self._entries[name]]

    def get(self, name: str) -> type:
        if name in self._loaded:
            return self._loaded[name]
        candidates = self._entries.get(name)
        if not candidates:
            raise PluginError(self.unknown_message(name))
        if len(candidates) > 1:
            who = ", ".join(f"{e.package} ({e.target})" for e in candidates)
            raise PluginError(f"{self.kind} '{name}' is registered by more than one package: {who}; "
                              "uninstall one of them")
        entry = candidates[0]
        try:
            component = entry.load()
        except Exception as exc:  # a broken plugin must name itself, not crash the others
            raise PluginError(f"{self.kind} '{name}' from package '{entry.package}' failed to load "
                              f"({entry.target}): {type(exc).__name__}: {exc}") from exc
        component.registered_name = name
        self._loaded[name] = component
        return component

    def unknown_message(self, name: str) -> str:
        known = self.names()
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        return f"unknown {self.kind} '{name}' (known: {', '.join(known) or 'none'}){hint}"


rheologies = Registry("rheology", "rheoflow.rheologies")
geometries = Registry("geometry", "rheoflow.geometries")
solvers = Registry("solver", "rheoflow.solvers")
REGISTRIES = {"rheology": rheologies, "geometry": geometries, "solver": solvers}
