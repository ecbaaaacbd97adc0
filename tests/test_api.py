"""What a notebook user meets: the result's repr, weights and scenarios edited in Python, the exports,
the plant a scenario names, Meshcat without a stray URL, and the live Meshcat script that waits."""

from __future__ import annotations

import dataclasses
import json
import os
import pty
import re
import select
import subprocess
import sys
import urllib.request

import numpy as np
import pytest

import roverarm_drake
from roverarm_drake.control.law import ControlWeights
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import Scenario, ScenarioError, SuccessConfig, load_scenario, parse_scenario

from .conftest import REPO, SCENARIOS, assert_one_line_error


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "roverarm_drake", *args], capture_output=True, text=True, timeout=300)


def test_the_repr_of_a_result_is_a_few_lines_and_no_arrays(paper_rk3):
    text = repr(paper_rk3)
    lines = text.splitlines()
    assert len(lines) <= 4 and len(text) < 600, text
    assert "scenario='paper'" in lines[0] and "plant='kinematic'" in lines[0]
    assert "success" in text and "final_time=3 s" in text and f"{len(paper_rk3.times)} samples" in text
    for name, values in paper_rk3.signals.items():
        assert f"{name}[{values.shape[1]}]" in text, name
    assert "array(" not in text and "[[" not in text  # no logged values


def test_the_repr_of_a_stopped_run_says_why(simulate_scenario):
    # The shipped scenario expects its stop (success.expect_stop); without that criterion the stop fails it.
    result = simulate_scenario("singularity_crossing_undamped")
    text = repr(result)
    assert len(text.splitlines()) <= 4, text
    assert "success (an expected stop): stopped at t = 0.86" in text and f"{len(result.times)} samples" in text
    scenario = dataclasses.replace(result.scenario, success=SuccessConfig())
    text = repr(simulate(scenario, name="undamped"))
    assert "failed: stopped at t = 0.86" in text


def test_weights_update_with_dataclasses_replace_and_are_checked():
    weights = ControlWeights([0.0] * 5, [1.0] * 5, [0.0, 0.1, 0.1, 0.0, 0.0])
    assert isinstance(weights.gains, np.ndarray) and weights.gains.dtype == float
    faster = dataclasses.replace(weights, gains=5 * weights.gains)
    np.testing.assert_array_equal(faster.gains, [0.0, 0.5, 0.5, 0.0, 0.0])
    np.testing.assert_array_equal(faster.task, weights.task)
    assert faster != weights and faster == dataclasses.replace(weights, gains=[0.0, 0.5, 0.5, 0.0, 0.0])
    with pytest.raises(ValueError, match="read-only"):
        faster.gains[1] = 3.0  # a copy that nobody changes behind the controller's back
    for bad in ([0.0, -1.0, 0.1, 0.0, 0.0], [0.0, np.nan, 0.0, 0.0, 0.0], [[0.0, 1.0]], ["fast"]):
        with pytest.raises(ValueError, match=r"^ControlWeights\.gains: expected a 1-D array"):
            dataclasses.replace(weights, gains=bad)


# (edit in Python, the same edit in the YAML file); both must give the same one-line message.
EDITS = [
    (
        {"feedback_gains": [0.0, 0.1, 0.1]},
        ("feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", "feedback_gains: [0, 0.1, 0.1]"),
    ),
    ({"feedback_gains": "fast"}, ("feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", "feedback_gains: fast")),
    ({"feedback_gains": [1.0, 0.1, 0.1, 0.0, 0.0]}, ("feedback_gains: [0.0,", "feedback_gains: [1.0,")),
    ({"simulation_duration": -3.0}, ("simulation_duration: 3.0", "simulation_duration: -3.0")),
    ({"plant": "rigid"}, ("log_period: 0.01", "log_period: 0.01\nplant: rigid")),
    (
        {"initial_configuration": [0.3, 0.15, 0.0]},
        ("[0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]", "[0.3, 0.15, 0.0]"),
    ),
]


@pytest.mark.parametrize(
    ("edit", "yaml_edit"), EDITS, ids=[f"{next(iter(edit))}-{k}" for k, (edit, _) in enumerate(EDITS)]
)
def test_a_scenario_edited_in_python_is_refused_as_the_file_is(paper, paper_yaml, edit, yaml_edit):
    old, new = yaml_edit
    assert old in paper_yaml, old
    with pytest.raises(ScenarioError) as from_file:
        parse_scenario(paper_yaml.replace(old, new, 1))
    with pytest.raises(ScenarioError) as from_python:
        dataclasses.replace(paper, **edit)
    message = str(from_python.value)
    assert message == str(from_file.value)
    assert message.startswith(next(iter(edit))) and "\n" not in message


def test_nested_edits_and_new_scenarios_are_checked(paper):
    with pytest.raises(ScenarioError, match=r"^motion\.duration: must be a finite number > 0 and <= 1e\+12, got -1"):
        dataclasses.replace(paper, motion=dataclasses.replace(paper.motion, duration=-1.0))
    with pytest.raises(ScenarioError, match=r"^motion\.duration: expected a number, got 'fast'$"):
        dataclasses.replace(paper, motion=dataclasses.replace(paper.motion, duration="fast"))
    with pytest.raises(ScenarioError, match=r"^robot: expected a RobotConfig, got 3$"):
        dataclasses.replace(paper, robot=3)
    with pytest.raises(ScenarioError, match=r"^robot\.rover_length: required key is missing$"):
        Scenario()
    long_value = "x" * 10_000
    with pytest.raises(ScenarioError) as error:
        dataclasses.replace(paper, plant=long_value)
    assert len(str(error.value)) < 200  # the value is echoed, cut short
    # Arrays are welcome, stored as the lists a file gives; the edited scenario runs as loaded ones do.
    edited = dataclasses.replace(paper, feedback_gains=np.array([0.0, 1.0, 1.0, 1.0, 1.0]))
    assert edited.feedback_gains == [0.0, 1.0, 1.0, 1.0, 1.0]
    rebuilt = Scenario(**{item.name: getattr(edited, item.name) for item in dataclasses.fields(Scenario)})
    assert repr(rebuilt) == repr(edited)


def test_files_still_load_and_name_their_plant():
    assert load_scenario("paper").plant == "kinematic"
    assert load_scenario("paper_multibody").plant == "multibody"
    with pytest.raises(ScenarioError, match=r"^plant: expected a string, got 3$"):
        parse_scenario((SCENARIOS / "paper.yaml").read_text() + "plant: 3\n")


def test_plot_figures_and_the_writers_are_exported_and_documented(paper_rk3, tmp_path):
    names = ["plot_figures", "summarize", "write_trajectory_csv", "write_diagnostics_csv", "write_summary_json"]
    names += ["read_trajectory_csv", "trajectory_columns", "diagnostics_columns", "simulate", "SimulationResult"]
    for name in names:
        assert name in roverarm_drake.__all__, name
        function = getattr(roverarm_drake, name)
        assert function.__doc__ and len(function.__doc__.strip()) > 20, name
    written = roverarm_drake.plot_figures(paper_rk3, tmp_path, prefix="paper_")
    assert len(written) == 5 and all(path.stat().st_size > 10_000 for path in written)
    roverarm_drake.write_trajectory_csv(paper_rk3, tmp_path / "trajectory.csv")
    columns = roverarm_drake.read_trajectory_csv(tmp_path / "trajectory.csv")
    np.testing.assert_array_equal(columns["t"], paper_rk3.times)
    roverarm_drake.write_summary_json(roverarm_drake.summarize(paper_rk3), tmp_path / "summary.json")
    assert json.loads((tmp_path / "summary.json").read_text())["num_samples"] == len(paper_rk3.times)


def test_the_cli_follows_the_scenarios_plant_unless_told_otherwise(tmp_path):
    """paper_multibody says plant: multibody; --html then needs no --plant and prints no Meshcat URL.

    The runs stop at 0.2 s, before the 2 s motion ends: they complete, miss the targets and exit 1
    with the one line that says so.
    """
    common = ("--duration", "0.2", "--no-figures")
    followed = run_cli(
        "simulate", "paper_multibody", "--out", str(tmp_path / "a"), "--html", str(tmp_path / "a.html"), *common
    )
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert (followed.returncode, summary["plant"], summary["completed"]) == (1, "multibody", True), followed.stderr
    assert (tmp_path / "a.html").stat().st_size > 100_000
    assert "http" not in followed.stdout + followed.stderr and "Meshcat" not in followed.stderr
    # Sampled controller: no note, only the line that says why the run is not a success.
    assert followed.stderr.strip().splitlines() == [_not_reached_line(followed.stderr)]
    told = run_cli("simulate", "paper_multibody", "--plant", "kinematic", "--out", str(tmp_path / "b"), *common)
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert (told.returncode, summary["plant"], summary["completed"]) == (1, "kinematic", True), told.stderr


def _not_reached_line(stderr: str) -> str:
    """The stderr line of a completed run that ended before its motion."""
    (line,) = [line for line in stderr.splitlines() if "targets not reached" in line]
    assert "the motion ends at t = 2 s" in line, stderr
    return line


def test_a_multibody_run_without_a_sample_period_says_it_is_slower(tmp_path):
    text = (SCENARIOS / "paper_multibody.yaml").read_text()
    old = "controller:\n  sample_period: 0.01"
    assert old in text
    scenario = tmp_path / "unsampled.yaml"
    scenario.write_text(text.replace(old, "controller: {}", 1))
    completed = run_cli("simulate", str(scenario), "--out", str(tmp_path / "out"), "--duration", "0.05", "--no-figures")
    assert completed.returncode == 1, completed.stderr  # completed, but stopped before the motion's end
    note, reason = completed.stderr.strip().splitlines()
    assert "note" in note and "controller.sample_period" in note, completed.stderr
    assert reason == _not_reached_line(completed.stderr)


def test_a_bad_plant_in_a_file_is_one_line(tmp_path):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text((SCENARIOS / "paper.yaml").read_text() + "plant: rigid\n")
    completed = run_cli("simulate", str(scenario), "--out", str(tmp_path / "out"))
    assert_one_line_error(completed, "plant")
    assert not (tmp_path / "out").exists()


LIVE = [sys.executable, str(REPO / "sims" / "multibody_live.py"), "--duration", "0.1", "--realtime-rate", "0"]


def test_the_live_script_without_a_terminal_exits_and_says_so():
    completed = subprocess.run(LIVE, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr
    assert re.search(r"^Meshcat: http://\S+$", completed.stdout, flags=re.M), completed.stdout
    assert "t = 0.100 s" in completed.stdout and "--linger" in completed.stdout


def _read_until(stream, text: str, timeout: float = 120.0) -> str:
    seen = ""
    while text not in seen:
        ready, _, _ = select.select([stream], [], [], timeout)
        assert ready, f"no {text!r} from the script within {timeout} s: {seen}"
        chunk = os.read(stream.fileno(), 4096).decode()
        assert chunk, f"the script ended before printing {text!r}: {seen}"
        seen += chunk
    return seen


def test_the_live_script_in_a_terminal_keeps_its_server_until_enter():
    controller, terminal = pty.openpty()
    process = subprocess.Popen(LIVE, stdin=terminal, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    os.close(terminal)
    try:
        url = re.search(r"Meshcat: (http://\S+)", _read_until(process.stdout, "to start the run")).group(1)
        os.write(controller, b"\n")
        _read_until(process.stdout, "to stop the Meshcat server")
        # The run is over and the script waits: a browser can still connect.
        with urllib.request.urlopen(url, timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
        assert process.poll() is None
        os.write(controller, b"\n")
        assert process.wait(timeout=60) == 0, process.stderr.read()
    finally:
        if process.poll() is None:
            process.kill()
        os.close(controller)
        process.stdout.close()
        process.stderr.close()


def test_the_live_script_refuses_a_negative_linger():
    completed = subprocess.run(
        [*LIVE, "--linger", "-1"], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300
    )
    assert completed.returncode == 2 and "Traceback" not in completed.stderr
    assert "--linger" in completed.stderr.strip().splitlines()[-1]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"duration": 1e9}, r"log_period: 0\.01 s over duration 1e\+09 s logs 1e\+11 samples"),
        ({"duration": float("nan")}, r"duration: must be a finite number > 0 s, got nan"),
        ({"duration": -1.0}, r"duration: must be a finite number > 0 s, got -1\.0"),
        ({"edit": 1e9}, r"log_period: 0\.01 s over simulation_duration 1e\+09 s"),
    ],
)
def test_simulate_refuses_a_run_too_long_for_its_settings_before_it_starts(change, message):
    scenario = load_scenario("paper")
    if "edit" in change:  # a scenario edited in place after it was validated
        scenario.simulation_duration = change.pop("edit")
    with pytest.raises(ScenarioError, match=message):  # refused before it runs (a run would not end)
        simulate(scenario, name="paper", **change)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("log_period", float("nan"), r"^log_period: must be a finite number > 0 and <= \S+, got nan"),
        ("log_period", -0.01, r"^log_period: must be a finite number > 0"),
        ("log_period", 0.0, r"^log_period: must be a finite number > 0"),
        ("log_period", True, r"^log_period: expected a number, got True"),
        ("simulation_duration", True, r"^simulation_duration: expected a number, got True"),
        ("max_step_size", 0.0, r"^simulator_config\.max_step_size: must be a finite number > 0"),
        ("max_step_size", float("nan"), r"^simulator_config\.max_step_size: must be a finite number > 0"),
        ("integration_scheme", "leapfrog", r"^simulator_config\.integration_scheme: 'leapfrog' is not one of "),
    ],
)
def test_simulate_refuses_run_settings_edited_in_place(field, value, message):
    """Once a Drake assertion that ended the interpreter (NaN, < 0), a ZeroDivisionError (0) or a
    RuntimeError (an unknown scheme): now the load-time check, a ValueError naming the field."""
    scenario = load_scenario("paper")
    if field in ("max_step_size", "integration_scheme"):
        setattr(scenario.simulator_config, field, value)
    else:
        setattr(scenario, field, value)
    with pytest.raises(ScenarioError, match=message) as error:
        simulate(scenario, name="paper", duration=0.1)
    assert isinstance(error.value, ValueError)


def test_simulate_refuses_a_boolean_duration():
    """``duration=True`` once ran for 1 s."""
    with pytest.raises(ScenarioError, match=r"^duration: must be a finite number > 0 s, got True"):
        simulate(load_scenario("paper"), name="paper", duration=True)


def test_the_version_comes_from_the_installed_metadata():
    import importlib.metadata
    import tomllib

    installed = importlib.metadata.version("roverarm_drake")
    assert roverarm_drake.__version__ == installed and re.fullmatch(r"\d+\.\d+\.\d+\S*", installed)
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert installed == project["version"]  # the metadata of the project this checkout installs
    completed = subprocess.run(
        [sys.executable, "-m", "roverarm_drake", "--version"], capture_output=True, text=True, timeout=300
    )
    assert completed.returncode == 0 and completed.stdout == f"roverarm-drake {installed}\n", completed
