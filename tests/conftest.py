"""Shared fixtures: configs small enough for the default suite."""
import os

import pytest

os.environ.setdefault("FIPY_SOLVERS", "scipy")


@pytest.fixture
def cli(capsys):
    """Run the CLI in-process; returns (exit code, stdout, stderr)."""
    from rheoflow.cli import main

    def call(*argv):
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return code, out, err

    return call
