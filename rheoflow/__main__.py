"""``python -m rheoflow``: the ``rheoflow`` command (see :mod:`rheoflow.cli`)."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
