"""Hostile or broken YAML: every config and study file goes through config.read_yaml, which refuses
an alias bomb, a recursive alias, deep nesting, a file that is not UTF-8 text, duplicate keys, with one
line and exit 2 (never a traceback, never a hang), and keeps yaml.safe_load semantics otherwise."""
import subprocess
import sys

import pytest

from rheoflow.config import MAX_YAML_ALIASES, MAX_YAML_DEPTH, load_yaml_text, read_yaml
from rheoflow.errors import ConfigError


def billion_laughs(levels: int = 9, width: int = 9) -> str:
    lines = ["a0: &a0 [" + ", ".join(['"lol"'] * width) + "]"]
    for k in range(1, levels):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


TEXTS = {  # name -> (file bytes, what the one line must say)
    "alias bomb": (billion_laughs().encode(), "YAML aliases expand to more than"),
    "alias bomb in a section": (b"geometry:\n  " + billion_laughs().replace("\n", "\n  ").encode(),
                                "expand to more than"),
    "too many aliases": (b"x: &x 1\ny: [" + b", ".join([b"*x"] * (MAX_YAML_ALIASES + 1)) + b"]\n",
                         f"more than {MAX_YAML_ALIASES} YAML aliases"),
    "recursive alias": (b"geometry: &g {kind: inclined_plane, again: *g}\n", "recursive alias"),
    "deep nesting": (b"[" * 100_000 + b"]" * 100_000 + b"\n", f"nesting deeper than {MAX_YAML_DEPTH} levels"),
    "deep block nesting": ("".join(f"{' ' * k}k{k}:\n" for k in range(150)).encode() + b" " * 150 + b"v: 1\n",
                           "nesting deeper than"),
    "latin-1": ("material:\n  d: 1.0e-3   # diamètre\n".encode("latin-1"), "not UTF-8 text (byte 0xe8 at line 2)"),
    "binary": (bytes(range(256)) * 4, "not a YAML text file"),
    "control character": (b"geometry:\n  kind: \"a\x07\"\n", "malformed YAML at line 2"),
    "duplicate section": (b"geometry: {theta_deg: 24}\nsolver: {cells: 20}\ngeometry: {theta_deg: 25}\n",
                          "geometry: duplicate key at line 3 (first at line 1)"),
    "duplicate key": (b"geometry:\n  theta_deg: 24\n  depth: 0.01\n  theta_deg: 25\n",
                      "geometry.theta_deg: duplicate key at line 4 (first at line 2)"),
    "duplicate in a list item": (b"plots:\n  - {x: a, y: [b]}\n  - x: a\n    y: [b]\n    x: c\n",
                                 "plots.1.x: duplicate key at line 5 (first at line 3)"),
    "duplicate spelled two ways": (b"solver:\n  cells: 20\n  'cells': 30\n", "solver.cells: duplicate key at line 3"),
    "python tag": (b"geometry: !!python/object/apply:os.system ['echo owned']\n", "malformed YAML"),
    "two documents": (b"geometry: {}\n---\nsolver: {}\n", "malformed YAML"),
}


@pytest.mark.parametrize("name", TEXTS)
@pytest.mark.parametrize("verb", ["validate", "run", "study"])
def test_refused_with_one_line_and_exit_2(name, verb, cli, tmp_path, monkeypatch):
    data, needle = TEXTS[name]
    path = tmp_path / "hazard.yaml"
    path.write_bytes(data)
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(verb, path)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err[:2000]
    assert lines[0].startswith(f"rheoflow: error: {path}: ") and needle in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hazard.yaml"]


@pytest.mark.parametrize("name", ["alias bomb", "deep nesting"])
def test_refused_at_once_in_a_fresh_process(name, tmp_path):
    """A hang would show here as a timeout (the bound), not as a slow pass."""
    path = tmp_path / "hazard.yaml"
    path.write_bytes(TEXTS[name][0])
    done = subprocess.run([sys.executable, "-m", "rheoflow", "validate", str(path)], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and TEXTS[name][1] in done.stderr


def test_a_study_base_file_is_read_the_same_way(cli, tmp_path):
    (tmp_path / "base.yaml").write_text(billion_laughs())
    study = tmp_path / "s.yaml"
    study.write_text("base: base.yaml\nsweep: {product: {geometry.theta_deg: [22]}}\n")
    code, _, err = cli("study", study, "--dry-run")
    assert code == 2 and err.count("\n") == 1 and "expand to more than" in err and "base.yaml" in err


@pytest.mark.parametrize("value, needle", [
    ("geometry={theta_deg: 24, theta_deg: 25}", "theta_deg: duplicate key"),
    ("geometry={" + ", ".join(billion_laughs().splitlines()) + "}", "expand to more than"),
])
def test_set_values_are_read_the_same_way(cli, value, needle):
    code, _, err = cli("validate", "--set", value)
    assert code == 2 and err.count("\n") == 1 and err.startswith("rheoflow: error: --set ") and needle in err


# -- what still works ------------------------------------------------------------------------------

def test_merge_keys_and_a_few_aliases_still_work(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("defaults: &d {theta_deg: 24, depth: 0.01}\n"
                    "geometry:\n  <<: *d\n  theta_deg: 25\n"  # an explicit key over a merged one: no duplicate
                    "list: [*d, *d]\n")
    data = read_yaml(path)
    assert data["geometry"] == {"theta_deg": 25, "depth": 0.01} and data["list"] == [data["defaults"]] * 2


def test_utf8_text_with_a_bom_and_accents_and_utf16(tmp_path, cli):
    path = tmp_path / "ok.yaml"
    path.write_bytes("\ufeffgeometry:   # pente en degrés\n  theta_deg: 24\n".encode("utf-8"))
    assert read_yaml(path) == {"geometry": {"theta_deg": 24}}
    path.write_bytes("geometry:\n  theta_deg: 23\n".encode("utf-16"))
    assert read_yaml(path) == {"geometry": {"theta_deg": 23}}
    code, out, _ = cli("validate", path)
    assert code == 0 and "theta_deg: 23" in out


def test_nesting_and_aliases_up_to_the_bounds_are_fine():
    assert load_yaml_text("[" * MAX_YAML_DEPTH + "]" * MAX_YAML_DEPTH) is not None
    shared = load_yaml_text("x: &x [1, 2]\ny: [" + ", ".join(["*x"] * MAX_YAML_ALIASES) + "]\n")
    assert len(shared["y"]) == MAX_YAML_ALIASES


def test_safe_load_semantics():
    text = "a: 1\nb: [1.5, yes, null, '3']\nc: {d: 2024-01-01}\n"
    import yaml

    assert load_yaml_text(text) == yaml.safe_load(text)
    with pytest.raises(yaml.YAMLError):
        load_yaml_text("!!python/name:os.system\n")


def test_not_a_file(tmp_path):
    with pytest.raises(ConfigError, match="is not a file"):
        read_yaml(tmp_path)
