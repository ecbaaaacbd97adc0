"""``simulate --html FILE`` never replaces one of the run's own files in ``--out``."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from .conftest import REPO, assert_one_line_error

ENVIRONMENT = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}


@pytest.mark.parametrize("name", ["summary.json", "run.json", "trajectory.csv", "fig3a_end_effector_path.png"])
def test_an_html_file_that_is_one_of_the_runs_own_files_is_refused_with_one_line(name, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"kept": true}\n')  # a previous run's
    command = ["simulate", "paper_multibody", "--out", str(out), "--duration", "0.05", "--html", str(out / name)]
    completed = subprocess.run(
        [sys.executable, "-m", "roverarm_drake", *command],
        capture_output=True,
        text=True,
        timeout=300,
        env=ENVIRONMENT,
    )
    assert_one_line_error(completed, "--html")
    assert name in completed.stderr and "own" in completed.stderr
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert (out / "summary.json").read_text() == '{"kept": true}\n'
