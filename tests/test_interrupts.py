"""Runs that stop early on purpose: SIGINT and SIGTERM, a state that stops being finite, and progress."""

from __future__ import annotations

import io
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from roverarm_drake.apps.bench import BenchSettings
from roverarm_drake.run.output_set import MANIFEST_NAME, STAGING_PREFIX
from roverarm_drake.run.results import read_trajectory_csv
from roverarm_drake.run.run_control import INTERRUPTED_EXIT_STATUS, RunControl
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import load_scenario

PROGRESS = re.compile(r"roverarm-drake: t = ([0-9.]+) of ([0-9.e+]+) s simulated, ([0-9.e+-]+)x real time")


def start_cli(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "roverarm_drake", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def signal_after(process: subprocess.Popen, marker: str, number: int) -> tuple[list[str], str, str]:
    """Send ``number`` once a stderr line contains ``marker``; the lines read before, and the rest of the output."""
    before = []
    for line in process.stderr:
        before.append(line)
        if marker in line:
            break
    process.send_signal(number)
    out, err = process.communicate(timeout=300)
    return before, out, err


def no_leftovers(folder: Path) -> bool:
    return not [p for p in folder.rglob("*") if p.name.startswith(STAGING_PREFIX) or p.name.endswith(".tmp")]


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_a_multibody_run_and_writes_what_it_computed(tmp_path, number):
    out = tmp_path / "out"
    process = start_cli(
        "simulate", "paper_multibody", "--plant", "multibody", "--duration", "60", "--no-figures",
        "--out", str(out), "--progress-after", "0",
    )  # fmt: skip
    before, _, err = signal_after(process, "s simulated", number)
    assert process.returncode == INTERRUPTED_EXIT_STATUS, err
    assert PROGRESS.search(before[-1]), before
    lines = [line for line in err.strip().splitlines() if not PROGRESS.search(line)]
    name = signal.Signals(number).name
    assert len(lines) == 1 and f"interrupted by {name}" in lines[0] and "Traceback" not in err, err

    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["success"] is False
    assert summary["failure_reason"].startswith(f"interrupted by {name} at t = ")
    assert 0 < summary["final_time"] < 60 and summary["wall_time"] > 0
    columns = read_trajectory_csv(out / "trajectory.csv")
    # Every log_period (the scenario's 0.02 s) with no gap, and the last row the instant it stopped.
    assert len(columns["t"]) >= 2 and columns["t"][-1] == pytest.approx(summary["final_time"], abs=1e-12)
    np.testing.assert_allclose(np.diff(columns["t"][:-1]), 0.02, atol=1e-9)
    assert 0 < columns["t"][-1] - columns["t"][-2] <= 0.02 + 1e-9
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["interrupted"] is True and {"summary.json", "trajectory.csv"} <= set(manifest["files"])
    assert no_leftovers(out)


def _catches_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a handler for SIGTERM (Python's own default leaves it uncaught)."""
    status = Path(f"/proc/{pid}/status").read_text()
    caught = int(re.search(r"^SigCgt:\s*([0-9a-f]+)$", status, re.MULTILINE).group(1), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


@pytest.mark.skipif(not Path("/proc/self/status").is_file(), reason="needs /proc")
@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_command_line_starts_is_one_line_and_writes_nothing(tmp_path, number):
    """The signal lands while Drake is imported (the first second): exit 130, one line, no traceback."""
    out = tmp_path / "out"
    process = start_cli("simulate", "paper", "--out", str(out))
    deadline = time.monotonic() + 30
    while not _catches_sigterm(process.pid) and time.monotonic() < deadline:
        time.sleep(0.001)
    process.send_signal(number)
    _, err = process.communicate(timeout=60)
    assert process.returncode == INTERRUPTED_EXIT_STATUS, err
    assert err.strip().splitlines() == [f"roverarm-drake: interrupted by {signal.Signals(number).name}"], err
    assert not out.exists()


def test_a_signal_stops_bench_and_writes_what_it_measured(tmp_path):
    out = tmp_path / "bench"
    process = start_cli("bench", "--quick", "--out", str(out))
    _, _, err = signal_after(process, "paper simulations", signal.SIGINT)
    assert process.returncode == INTERRUPTED_EXIT_STATUS, err
    assert "Traceback" not in err and "interrupted by SIGINT" in err.strip().splitlines()[-1]
    data = json.loads((out / "bench.json").read_text())
    assert data["interrupted"] is True and data["interrupted_reason"] == "interrupted by SIGINT"
    assert [step["num_links"] for step in data["controller_step"]] == list(BenchSettings.quick_settings().link_counts)
    assert "sweep" not in data
    assert json.loads((out / MANIFEST_NAME).read_text())["interrupted"] is True
    assert no_leftovers(out)


def test_a_stop_request_ends_the_run_at_the_next_step():
    control = RunControl(progress_after=None)
    control.request_stop("interrupted by a test")
    result = simulate(load_scenario("paper"), name="paper", control=control)
    assert result.interrupted and not result.success
    assert result.failure_reason.startswith("interrupted by a test at t = ")
    assert result.final_time < 0.05 and result.num_steps <= 1
    assert result.wall_time > 0


def test_a_diverging_run_stops_where_the_state_stops_being_finite():
    """Euler at K h = 10 (the loader refuses it; set here after loading): the error grows 9x a step."""
    scenario = load_scenario("paper_euler")
    scenario.feedback_gains = [0.0, 1000.0, 1000.0, 1000.0, 1000.0]
    with np.errstate(all="ignore"):
        result = simulate(scenario, name="diverging", duration=3.5)
    assert not result.success and not result.interrupted
    assert "the state is no longer finite" in result.failure_reason
    assert "nonholonomic_rover_arm_plant" in result.failure_reason
    # 9^n passes 1e308 near n = 320 steps of 0.01 s: the run ends there, not at 3.5 s, and its
    # results end at the last logged sample that is still finite, one step before.
    assert result.failure_reason.startswith("stopped at t = 3.0")
    assert 2.98 <= result.final_time <= 3.05
    assert result.wall_time > 0


def test_progress_reports_simulated_time_and_real_time_factor():
    stream = io.StringIO()
    control = RunControl(progress_after=0.0, progress_every=0.0, stream=stream)
    result = simulate(load_scenario("paper"), name="paper", duration=0.5, control=control)
    assert result.completed and not result.interrupted
    matches = [PROGRESS.search(line) for line in stream.getvalue().splitlines()]
    assert matches and all(matches)
    times = [float(match.group(1)) for match in matches]
    assert times == sorted(times) and times[0] >= 0 and times[-1] <= 0.5
    assert {match.group(2) for match in matches} == {"0.5"}
    assert len(matches) <= result.num_steps + 1
    quiet = io.StringIO()
    simulate(load_scenario("paper"), name="paper", duration=0.2, control=RunControl(progress_after=None, stream=quiet))
    assert quiet.getvalue() == ""


def test_error_control_that_shrinks_the_steps_without_end_stops_the_run(paper_yaml):
    """A joint-limit task with a 2e6 rad range has a Jacobian row of about 1e-12 at the start: with
    W_v = 0 the rates are huge and error control would take steps of 1e-13 s for ever."""
    from roverarm_drake.scenario.schema import parse_scenario

    text = paper_yaml.replace(
        "[!RoverHeading {}, !ElbowAngle {joint: 2}]",
        "[!JointLimitDistance {joint: 1, lower: -1.0e6, upper: 1.0e6}, !ElbowAngle {joint: 2}]",
    )
    result = simulate(parse_scenario(text), name="stiff")
    assert not result.success and not result.interrupted
    assert "error control asked for steps below 3e-11 s" in result.failure_reason  # 3 s / 1e8 / 1000
    assert result.final_time < 1e-6
