"""The one way rheoflow draws: matplotlib imported on use, with the file-only Agg backend (the
``plot`` extra, ``pip install 'rheoflow[plot]'``), and figures saved into folders made as needed."""
from __future__ import annotations

from pathlib import Path

from .errors import ConfigError


def pyplot(required: bool = True):
    """``matplotlib.pyplot``; without matplotlib a ConfigError, or None where the figure is optional."""
    try:
        import matplotlib
    except ImportError:
        if required:
            raise ConfigError("plotting needs matplotlib: pip install 'rheoflow[plot]'") from None
        return None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str | Path, dpi: int = 120, **options) -> Path:
    """Write ``fig`` to ``path`` (its folder made if missing) and release it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, **options)
    plt.close(fig)
    return path
