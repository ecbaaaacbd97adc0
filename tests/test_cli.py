"""The command line, run as a user runs it: outputs, determinism, bad input, failures midway."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roverarm_drake.run.results import read_trajectory_csv
from roverarm_drake.scenario.schema import load_scenario

from .conftest import SCENARIOS, assert_one_line_error, shipped_scenarios
from .test_bad_input import run_main

PAPER_COLUMNS = (
    "t,x_f,y_f,phi,theta_1,theta_2,x_e,y_e,x_e_desired,y_e_desired,v,gamma,rear_axle_lateral_speed,"
    "RoverHeading,ElbowAngle_2,RoverHeading_desired,ElbowAngle_2_desired"
)
SYSTEMS = ("task_trajectory_source", "configuration_controller", "nonholonomic_rover_arm_plant")


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "roverarm_drake", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


@pytest.fixture(scope="module")
def paper_outputs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("paper")
    completed = run_cli("simulate", "paper", "--out", str(folder))
    assert completed.returncode == 0, completed.stderr
    return folder


def test_simulate_writes_the_contracted_outputs(paper_outputs):
    header = (paper_outputs / "trajectory.csv").read_text().splitlines()[0]
    assert header == PAPER_COLUMNS
    columns = read_trajectory_csv(paper_outputs / "trajectory.csv")
    np.testing.assert_allclose(columns["t"], np.arange(301) * 0.01, atol=1e-12)
    np.testing.assert_allclose([columns["x_e"][-1], columns["y_e"][-1]], [0.6518, 0.45], atol=1e-8)
    summary = json.loads((paper_outputs / "summary.json").read_text())
    assert summary["scenario"] == "paper" and summary["plant"] == "kinematic" and summary["success"]
    assert summary["at_motion_end"]["end_effector_error"] < 1e-5  # 0.01 mm, RK3 at accuracy 1e-6
    assert summary["max_abs_nonholonomic_residual"] < 1e-14
    assert summary["wall_time"] > 0
    for figure in ("fig3a_end_effector_path", "fig3b_extra_tasks", "fig3c_rover_path", "fig3d_joint_angles"):
        assert (paper_outputs / f"{figure}.png").stat().st_size > 10_000, figure
    graph = (paper_outputs / "diagram.dot").read_text()
    for system in SYSTEMS:
        assert f"name={system}" in graph, system


def test_two_runs_write_identical_trajectories(paper_outputs, tmp_path):
    completed = run_cli("simulate", "paper", "--out", str(tmp_path), "--no-figures")
    assert completed.returncode == 0, completed.stderr
    assert (tmp_path / "trajectory.csv").read_bytes() == (paper_outputs / "trajectory.csv").read_bytes()


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("link_lengths: [0.10, 0.10]", "link_lengths: [0.10, 0.10, 0.10]", "initial_configuration"),
        ("!ElbowAngle {joint: 2}", "!Wrist {joint: 2}", "extra_tasks[1]: unknown task !Wrist"),
        ("nonholonomic: 1.0", "nonholonomic: -1.0", "weights.nonholonomic"),
        ("feedback_gains: [0.0,", "feedback_gains: [1.0,", "feedback_gains[0]"),
        ("log_period: 0.01", "log_period: 0.01\ncolour: red", "colour"),
        ("link_lengths: [0.10, 0.10]", "link_lengths: 0.1", "robot.link_lengths"),
        ("rover_length: 0.20", "rover_length: abc", "robot.rover_length"),
        ("nonholonomic: 1.0", "nonholonomic: 1.0\n  bogus: 2", "weights.bogus"),
        ("!ElbowAngle {joint: 2}", "!ElbowAngle {joint: two}", "extra_tasks[1].joint"),
    ],
)
def test_bad_input_is_one_line_and_loses_nothing(paper_yaml, tmp_path, old, new, field):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(paper_yaml.replace(old, new, 1))
    out = tmp_path / "out"
    out.mkdir()
    (out / "trajectory.csv").write_text("an earlier run\n")
    (out / "notes.txt").write_text("keep me\n")
    completed = run_cli("simulate", str(scenario), "--out", str(out))
    assert_one_line_error(completed, field)
    assert (out / "trajectory.csv").read_text() == "an earlier run\n"
    assert sorted(path.name for path in out.iterdir()) == ["notes.txt", "trajectory.csv"]


def test_unknown_scenario_name_and_bad_options(tmp_path):
    completed = run_cli("simulate", "nowhere", "--out", str(tmp_path))
    assert completed.returncode == 2 and "paper" in completed.stderr and "Traceback" not in completed.stderr
    completed = run_cli("simulate", "paper", "--out", str(tmp_path), "--plant", "hovercraft")
    assert completed.returncode == 2 and "--plant" in completed.stderr
    completed = run_cli("simulate", "paper", "--out", str(tmp_path), "--duration", "-1")
    assert completed.returncode == 2 and "--duration" in completed.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_run_that_fails_midway_writes_what_it_computed(paper_yaml, tmp_path):
    """The tip is driven onto the vehicle's lateral axis with W_v = 0: J turns singular near t = 0.86 s."""
    text = paper_yaml.replace("end_effector_target: [0.6518, 0.45]", "end_effector_target: [0.40, 0.21]")
    text = text.replace("extra_task_target: [0.5235987756, 1.5707963268]", "extra_task_target: [0.0, 0.5235987756]")
    scenario = tmp_path / "crossing.yaml"
    scenario.write_text(text)
    completed = run_cli("simulate", str(scenario), "--out", str(tmp_path / "out"), "--no-figures")
    assert completed.returncode == 1
    assert "singular" in completed.stderr and "Traceback" not in completed.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["success"] is False and "singular" in summary["failure_reason"]
    assert 0.5 < summary["final_time"] < 1.0
    columns = read_trajectory_csv(tmp_path / "out" / "trajectory.csv")
    assert 50 < len(columns["t"]) <= 101
    assert columns["t"][-1] <= summary["final_time"]
    # The tip approached the lateral axis: the last logged determinant is small but the rates were finite.
    assert np.all(np.isfinite(columns["v"]))


def test_diagrams_command_writes_graphs_that_name_the_systems(tmp_path):
    """The committed graphs against fresh ones: tests/test_artifacts.py."""
    completed = run_cli("diagrams", "--out", str(tmp_path))
    assert completed.returncode == 0, completed.stderr
    graph = (tmp_path / "kinematic_diagram.dot").read_text()
    assert all(f"name={system}" in graph for system in SYSTEMS)
    if "Graphviz 'dot' is not installed" not in completed.stderr:
        assert (tmp_path / "kinematic_diagram.svg").read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("name", shipped_scenarios())
def test_every_shipped_scenario_runs_briefly(name, tmp_path, capsys):
    # In this process (``main``, as the console script calls it): the CLI's own start is tested elsewhere.
    path, out = SCENARIOS / f"{name}.yaml", tmp_path / name
    status, _, err = run_main(["simulate", str(path), "--out", str(out), "--duration", "0.2", "--no-figures"], capsys)
    # Every shipped motion lasts longer than 0.2 s: the run completes, the targets are not reached.
    assert status == 1, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] and not summary["success"]
    assert "after the run's end at t = 0.2 s" in summary["why_targets_not_reached"][0]
    columns = read_trajectory_csv(out / "trajectory.csv")
    np.testing.assert_allclose(columns["t"][-1], 0.2, atol=1e-12)
    limits = load_scenario(path).limits
    if limits is None:
        tracking = np.hypot(columns["x_e"] - columns["x_e_desired"], columns["y_e"] - columns["y_e_desired"])
        assert np.max(tracking) < 1e-3
    else:
        if limits.max_steering_angle is not None:
            assert np.max(np.abs(columns["gamma"])) <= limits.max_steering_angle + 1e-9
        if limits.max_speed is not None:
            assert np.max(np.abs(columns["v"])) <= limits.max_speed * (1 + 1e-9)


def test_a_scenario_whose_model_package_is_not_installed_is_refused_in_one_line(tmp_path):
    text = (
        (SCENARIOS / "panda_on_rover.yaml")
        .read_text()
        .replace("package://example-robot-data/", "package://no-such-robots/")
    )
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(text)
    completed = run_cli("simulate", str(scenario), "--out", str(tmp_path / "out"), "--no-figures")
    assert_one_line_error(completed, "robot.arm.file")
    assert "no package 'no-such-robots'" in completed.stderr and not (tmp_path / "out").exists()


def test_unusable_output_folders_and_durations_are_refused_before_running(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder\n")
    for out, option in ((blocker, "--out"), (blocker / "sub", "--out")):
        completed = run_cli("simulate", "paper", "--out", str(out), "--no-figures")
        assert completed.returncode == 2 and option in completed.stderr, completed.stderr
        assert "Traceback" not in completed.stderr
    completed = run_cli("simulate", "paper", "--out", str(tmp_path / "o"), "--duration", "inf")
    assert completed.returncode == 2 and "--duration" in completed.stderr
    assert blocker.read_text() == "not a folder\n" and not (tmp_path / "o").exists()


def test_written_files_have_the_usual_permissions(paper_outputs):
    """Written through a temporary file, yet with the mode open() would give under the umask."""
    umask = os.umask(0)
    os.umask(umask)
    for name in ("trajectory.csv", "summary.json", "diagnostics.csv"):
        mode = (paper_outputs / name).stat().st_mode & 0o777
        assert mode == 0o666 & ~umask, f"{name}: {oct(mode)}"


def test_an_output_file_in_a_missing_folder_is_refused_and_nothing_is_created(tmp_path, capsys):
    """As docs/input_and_outputs.md says: a missing parent of an output file is exit status 2 (only
    ``--out`` folders are created); ``model --out`` once created the folders."""
    from roverarm_drake.apps.cli import main

    status = main(["model", "paper", "--out", str(tmp_path / "missing" / "deeper" / "model.sdf")])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "Traceback" not in err and len(err.splitlines()) == 1, err
    assert "--out:" in err and "does not exist" in err, err
    html = str(tmp_path / "no" / "a.html")
    status = main(["simulate", "paper", "--plant", "multibody", "--out", str(tmp_path / "out"), "--html", html])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "--html: the folder" in err and "does not exist" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    # A file in a folder that exists is written.
    assert main(["model", "paper", "--out", str(tmp_path / "model.sdf")]) == 0
    assert (tmp_path / "model.sdf").read_text().lstrip().startswith("<?xml")


def test_a_missing_graphviz_is_said_once_on_stderr(tmp_path, capsys, monkeypatch):
    """Without ``dot`` on the PATH: the .dot graphs, no .svg, and one line that says so."""
    from roverarm_drake.apps.cli import main
    from roverarm_drake.run.graphs import GRAPHVIZ_MISSING

    monkeypatch.setenv("PATH", str(tmp_path / "no-programs-here"))
    assert main(["diagrams", "--out", str(tmp_path / "graphs")]) == 0  # three graphs
    err = capsys.readouterr().err
    assert err.splitlines() == [f"roverarm-drake: {GRAPHVIZ_MISSING}"], err
    assert "apt-get install graphviz" in GRAPHVIZ_MISSING
    assert len(list((tmp_path / "graphs").glob("*.dot"))) == 6 and not list((tmp_path / "graphs").glob("*.svg"))
    status = main(["simulate", "paper", "--duration", "1.05", "--no-figures", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert status == 0 and err.splitlines() == [f"roverarm-drake: {GRAPHVIZ_MISSING}"], err
    assert (tmp_path / "run" / "diagram.dot").is_file() and not (tmp_path / "run" / "diagram.svg").exists()


@pytest.mark.parametrize("name", ["summary.json", "run.json", "fig3a_end_effector_path.png", "diagram.svg"])
def test_an_html_page_that_would_replace_a_file_of_the_set_is_refused(tmp_path, capsys, name):
    """``--html O/summary.json`` once replaced the run's summary with the page, in a set run.json called complete."""
    from roverarm_drake.apps.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_text("before\n")
    status = main(["simulate", "paper_multibody", "--out", str(out), "--html", str(out / name)])
    err = capsys.readouterr().err.strip()
    assert status == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "--html:" in err and "a file of the run's own set" in err, err
    assert sorted(p.name for p in out.iterdir()) == [name] and (out / name).read_text() == "before\n"
