"""The README's two commands are the public entry: CI must run exactly the test command it shows."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def commands():
    return re.findall(r"```bash\n(python3 -m venv[^\n]*)\n```", (ROOT / "README.md").read_text())


def test_readme_has_the_two_commands():
    run, test = commands()[:2]
    assert "rheoflow run configs/" in run
    assert "pytest" in test and "[test]" in test


def test_ci_runs_the_readme_test_command_verbatim():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert commands()[1] in ci


def test_the_main_job_config_exists():
    config = re.search(r"rheoflow run (\S+\.yaml)", commands()[0]).group(1)
    assert (ROOT / config).is_file()
