"""Files that are not complete rheoflow results (issue 13, item 7): `rheoflow.load` raises
ResultFileError naming what is wrong, `rheoflow plot` and `export` print one line and exit 2."""
from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

import rheoflow
from rheoflow.checksum import reseal
from rheoflow.errors import ConfigError, ResultFileError


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("good") / "good.h5"
    rheoflow.run({"solver": {"cells": 12}}, output=path)
    return path


def copy(good, tmp_path, edit=None, name="bad.h5"):
    """``good`` edited by ``edit`` and resealed (its checksum made to match), so that what is checked is
    the reader's account of the structure, not the checksum (tests/test_checksum.py checks that)."""
    path = tmp_path / name
    shutil.copy(good, path)
    if edit is not None:
        with h5py.File(path, "r+") as f:
            edit(f)
        reseal(path)
    return path


def _set(f, key, value):
    f.attrs[key] = value


def _replace(f, path, data):
    del f[path]
    f[path] = data


CASES = {
    "no converged": (lambda f: f.attrs.__delitem__("converged"), "root attribute 'converged' missing"),
    "iterations text": (lambda f: _set(f, "iterations", "many"), "root attribute 'iterations' is 'many', expected an integer"),
    "wall time text": (lambda f: _set(f, "wall_time_s", "soon"), "root attribute 'wall_time_s' is 'soon', expected a number"),
    "config not yaml": (lambda f: _set(f, "config", "a: [1, 2"), "config"),
    "config a list": (lambda f: _set(f, "config", "- 1\n- 2\n"), "root attribute 'config' is not a YAML mapping"),
    "no mesh": (lambda f: f.__delitem__("mesh"), "group /mesh missing"),
    "no fields": (lambda f: f.__delitem__("fields"), "group /fields missing"),
    "field as text": (lambda f: _replace(f, "fields/u", np.array([b"x"] * 12)), "/fields/u holds |S1 values, expected numbers"),
    "field short": (lambda f: _replace(f, "fields/u", np.zeros(5)), "/fields/u has shape (5,), but the mesh is (12,)"),
    "mesh 2-D": (lambda f: _replace(f, "mesh/z", np.zeros((12, 2))), "/mesh/z has shape (12, 2)"),
    "group as dataset": (lambda f: (f.__delitem__("diagnostics"), f.create_dataset("diagnostics", data=1.0)),
                         "/diagnostics is not a group"),
    "dataset as group": (lambda f: (f.__delitem__("fields/u"), f.create_group("fields/u")), "/fields/u is not a dataset"),
    "bad attribute units": (lambda f: _set(f["diagnostics"], "attribute_units", "- a\n"), "attribute_units"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_an_incomplete_file_is_refused_with_what_is_missing(good, tmp_path, cli, case):
    edit, message = CASES[case]
    path = copy(good, tmp_path, edit)
    with pytest.raises(ResultFileError) as info:
        rheoflow.load(path)
    assert message in str(info.value) and str(path) in str(info.value)
    assert "\n" not in str(info.value)
    for verb, out in (("plot", "x.png"), ("export", "x.vtu")):
        code, stdout, err = cli(verb, path, "-o", tmp_path / out)
        assert code == 2, (verb, err)
        assert err.count("\n") == 1 and err.startswith("rheoflow: error: ") and message in err
        assert not (tmp_path / out).exists()


def test_not_hdf5_truncated_and_corrupted_files(good, tmp_path, cli):
    text = tmp_path / "text.h5"
    text.write_text("not a result\n")
    data = good.read_bytes()
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(data[: len(data) // 2])
    empty = tmp_path / "empty.h5"
    empty.write_bytes(b"")
    for path, message in ((text, "is not an HDF5 result file"), (truncated, "do not match its checksum"),
                          (empty, "is not an HDF5 result file")):
        with pytest.raises(ResultFileError, match=message):
            rheoflow.load(path)
        code, _, err = cli("plot", path, "-o", tmp_path / "p.png")
        assert code == 2 and err.count("\n") == 1 and message in err
    # bytes overwritten inside every dataset's data: the checksum refuses them before HDF5 reads them
    with h5py.File(good) as f:
        offsets = [f[name].id.get_offset() for name in ("fields/u", "mesh/z", "convergence/residual_history")]
    for k, offset in enumerate(offsets):
        corrupt = bytearray(data)
        corrupt[offset:offset + 64] = b"\xff" * 64
        path = tmp_path / f"corrupt{k}.h5"
        path.write_bytes(bytes(corrupt))
        with pytest.raises(ResultFileError, match=f"{path}: damaged result file: its bytes do not match its checksum"):
            rheoflow.load(path)
    # a damaged header (the checksum line, or the HDF5 superblock) cannot be mistaken for a result
    for at in (0, 512):
        header = bytearray(data)
        header[at:at + 8] = b"\x00" * 8
        (tmp_path / "header.h5").write_bytes(bytes(header))
        with pytest.raises(ResultFileError):
            rheoflow.load(tmp_path / "header.h5")


def test_random_damage_anywhere_is_refused_never_a_traceback(good, tmp_path):
    data = good.read_bytes()
    rng = np.random.default_rng(2)  # some damage costs HDF5 seconds to refuse (seed 13 hits one): keep the suite fast
    path = tmp_path / "fuzz.h5"
    refused = 0
    for _ in range(30):
        damaged = bytearray(data)
        at = int(rng.integers(0, len(data) - 16))
        damaged[at:at + 16] = rng.integers(0, 256, 16, dtype=np.uint8).tobytes()
        path.write_bytes(bytes(damaged))
        try:
            rheoflow.load(path)
        except ResultFileError:
            refused += 1
    assert refused == 30


def test_a_foreign_hdf5_file_names_the_first_missing_piece(tmp_path, cli):
    path = tmp_path / "foreign.h5"
    with h5py.File(path, "w") as f:
        f["temperature"] = np.arange(3.0)
    # it carries no checksum either: said as a warning before the missing piece is refused
    with pytest.warns(UserWarning, match="carries no checksum"), \
            pytest.raises(ResultFileError, match="is not a complete rheoflow result: root attribute 'converged' missing"):
        rheoflow.load(path)
    code, _, err = cli("export", path, "-o", tmp_path / "f.vtu")
    assert code == 2 and "root attribute 'converged' missing" in err


def test_errors_are_typed_config_errors_with_exit_code_2(tmp_path):
    assert issubclass(ResultFileError, ConfigError) and ResultFileError.exit_code == 2
    with pytest.raises(ResultFileError, match="not found"):
        rheoflow.load(tmp_path / "missing.h5")
    with pytest.raises(ResultFileError, match="is not a file"):
        rheoflow.load(tmp_path)
