"""The code stays ruff-clean (lint and format), as the project's standards ask."""

from __future__ import annotations

import subprocess

import pytest

from .conftest import REPO, environment_command


@pytest.mark.parametrize("command", [["check", "."], ["format", "--check", "."]])
def test_ruff(command):
    ruff = environment_command("ruff")
    assert ruff, "ruff is a test dependency: pip install -e '.[test]'"
    completed = subprocess.run([ruff, *command], cwd=REPO, capture_output=True, text=True)
    assert completed.returncode == 0, completed.stdout + completed.stderr
