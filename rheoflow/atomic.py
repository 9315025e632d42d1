"""The one way rheoflow writes a file: atomically, and never over an existing file unless asked.

The content is written to a temporary file of a unique name (``.NAME.<random>.tmp``, so that two
writers never share one) in the destination's folder, then moved into place when complete: a crash
leaves no half-written file, and a reader sees the old file or the new one, never a mix. Without
``overwrite`` the move is a hard link, which fails rather than replaces if the file appeared meanwhile.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

from .errors import ConfigError


def exists_message(path: Path) -> str:
    return f"output {path} exists; choose another path (-o) or pass --overwrite"


def atomic_write(path: str | os.PathLike, write: Callable[[str], None], overwrite: bool = False) -> Path:
    """Call ``write(temporary_name)`` to produce the file, then move it to ``path``."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise ConfigError(exists_message(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        if overwrite:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)  # fails, rather than overwrites, if the file appeared meanwhile
    except FileExistsError:
        raise ConfigError(exists_message(path)) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def write_text(path: str | os.PathLike, text: str, overwrite: bool = False, newline: str | None = None) -> Path:
    def write(tmp):
        with open(tmp, "w", newline=newline) as f:
            f.write(text)

    return atomic_write(path, write, overwrite)
