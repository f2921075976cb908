"""CI enforces the lint rules and the types the code keeps (issue 19).

``ruff check`` runs with the rule set of ``[tool.ruff.lint]`` in pyproject.toml on the package,
``tests/``, ``benchmarks/`` and ``tools/``, and ``mypy`` with ``[tool.mypy]`` on the package,
``benchmarks/`` and ``tools/``;
both must report nothing. They are part of the ``[test]`` extra, so the README's test command
(what ``.ci/run`` runs) covers them.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _tool(name: str) -> list[str]:
    exe = shutil.which(name, path=str(Path(sys.executable).parent)) or shutil.which(name)
    if exe is None:
        pytest.fail(f"{name} is not installed: it is part of the [test] extra "
                    '(pip install -e ".[test]")')
    return [exe]


def test_the_test_extra_installs_the_checkers():
    extra = " ".join(CONFIG["project"]["optional-dependencies"]["test"])
    assert "ruff" in extra and "mypy" in extra


def test_the_rule_set_is_the_agreed_one():
    lint = CONFIG["tool"]["ruff"]["lint"]
    assert {"E", "F", "W", "I", "B", "UP", "SIM", "C4", "PL", "C90", "RUF"} <= set(lint["select"])
    assert lint["mccabe"]["max-complexity"] == 14
    assert lint["pylint"]["max-args"] == 10
    assert CONFIG["tool"]["ruff"]["line-length"] == 100


def test_ruff_check_is_clean():
    """The package, its tests, the benchmarks and the tools keep the same rules."""
    proc = subprocess.run([*_tool("ruff"), "check", "--no-cache", "sumo_ridepool", "tests",
                           "benchmarks", "tools"], cwd=ROOT,
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_ruff_finds_a_violation(tmp_path):
    """The check is real: a too complex, over-long function in the package's style fails."""
    bad = tmp_path / "bad.py"
    branches = "".join(f"    if x == {i}:\n        return {i}\n" for i in range(16))
    bad.write_text(f"def f(x):\n{branches}    return -1\n" + "y = 1  # " + "x" * 100 + "\n")
    proc = subprocess.run([*_tool("ruff"), "check", "--no-cache", "--config",
                           str(ROOT / "pyproject.toml"), str(bad)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 1
    assert "C901" in proc.stdout and "E501" in proc.stdout


def test_mypy_is_clean():
    proc = subprocess.run(_tool("mypy"),
                          cwd=ROOT, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
