"""Fake plugin distributions for tests: a ``*.dist-info`` folder (METADATA, entry_points.txt) and its
modules in a folder put on ``sys.path``, so that the registries find them exactly as they find an
installed package; :meth:`FakeDistributions.close` undoes everything.

    fakes = FakeDistributions(tmp_path)
    fakes.add("my-plugin", {"rheoflow.rheologies": {"my_law": "my_mod:MyLaw"}}, {"my_mod": SOURCE})
    ...
    fakes.close()
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

from .. import registry


class FakeDistributions:
    """Distributions written into ``root`` (on sys.path from construction until :meth:`close`)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.modules: list[str] = []
        sys.path.insert(0, str(self.root))

    def add(self, dist: str, entry_points: dict[str, dict[str, str]], modules: dict[str, str]) -> None:
        """One distribution ``dist``: ``entry_points`` maps a group to ``{name: "module:attribute"}``,
        ``modules`` a module name to its source."""
        info = self.root / f"{dist.replace('-', '_')}-0.1.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
        (info / "entry_points.txt").write_text("\n".join(
            f"[{group}]\n" + "".join(f"{name} = {target}\n" for name, target in entries.items())
            for group, entries in entry_points.items()))
        for module, source in modules.items():
            (self.root / f"{module}.py").write_text(source)
            self.modules.append(module)
        self._refresh()

    def close(self) -> None:
        sys.path.remove(str(self.root))
        for module in self.modules:
            sys.modules.pop(module, None)
        self._refresh()

    @staticmethod
    def _refresh() -> None:
        importlib.invalidate_caches()
        for reg in registry.REGISTRIES.values():
            reg.refresh()
