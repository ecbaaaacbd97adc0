"""The pytest plugin roverarm_drake.testing: its registration, its fixture, and each assertion passing
on a real run and failing, with a message that names the quantity, its worst value, the time and the
tolerance, on a real run that violates it."""

from __future__ import annotations

import importlib
import math
import os
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from roverarm_drake.results import summarize
from roverarm_drake.scenario import LimitsConfig, ScenarioError, load_scenario
from roverarm_drake.testing import (
    assert_no_slip,
    assert_nonholonomic,
    assert_reaches,
    assert_within_limits,
    run_scenario,
    with_overrides,
)

from .conftest import REPO

#: pytest with the plugin loaded by name, as its installed entry point loads it. Autoloading is off in
#: these runs, so an installed entry point (``pip install -e .``) does not register the module a second time.
PLUGIN_ENV = {**os.environ, "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"}
PYTEST_WITH_THE_PLUGIN = [
    sys.executable,
    "-m",
    "pytest",
    "-q",
    "-p",
    "roverarm_drake.testing",
    "-p",
    "no:cacheprovider",
]
SLIPPERY = {"duration": 1.0, "overrides": {"multibody.friction": 0.001}}


def _reported(message: str, unit: str) -> tuple[float, float]:
    """The worst value and its time, as a failure message states them."""
    match = re.search(rf"reached (\S+) {re.escape(unit)} at t = (\S+) s", message)
    assert match, message
    return float(match.group(1)), float(match.group(2))


def test_the_entry_point_names_the_plugin_module():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    module = importlib.import_module(project["entry-points"]["pytest11"]["roverarm_drake"])
    assert module.__name__ == "roverarm_drake.testing"
    for name in (
        "simulate_scenario",
        "assert_reaches",
        "assert_nonholonomic",
        "assert_within_limits",
        "assert_no_slip",
    ):
        assert callable(getattr(module, name)), name


def test_loading_the_plugin_loads_neither_drake_nor_matplotlib():
    """Every pytest run of an environment with the package installed loads the plugin."""
    code = "import sys, roverarm_drake.testing; print(sorted({'pydrake', 'matplotlib'} & set(sys.modules)))"
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.strip() == "[]"


USER_TESTS = """
from roverarm_drake.testing import assert_nonholonomic, assert_reaches

RUNS = []


def test_paper_reaches(simulate_scenario):
    RUNS.append(simulate_scenario("paper"))
    assert_reaches(RUNS[0], tolerance=1e-5)
    assert_nonholonomic(RUNS[0], tolerance=1e-12)


def test_the_run_is_shared(simulate_scenario):
    assert simulate_scenario("paper") is RUNS[0]
    assert simulate_scenario("paper", duration=1.0) is not RUNS[0]


def test_the_undamped_crossing_does_not_reach(simulate_scenario):
    assert_reaches(simulate_scenario("singularity_crossing_undamped"), tolerance=1e-3)
"""


def test_a_users_tests_get_the_fixture_and_the_assertions(tmp_path):
    """As with the installed entry point: the plugin loaded by name, in a folder with no conftest."""
    (tmp_path / "test_user.py").write_text(USER_TESTS)
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    completed = subprocess.run(
        PYTEST_WITH_THE_PLUGIN,
        env=PLUGIN_ENV,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert "1 failed, 2 passed" in completed.stdout, completed.stdout
    assert "AssertionError: assert_reaches: the run stopped early (stopped at t = 0.86" in completed.stdout


def test_the_projects_conftest_does_not_register_the_plugin_twice():
    """With the plugin loaded already (as the entry point does), the suite's conftest leaves it be."""
    completed = subprocess.run(
        [*PYTEST_WITH_THE_PLUGIN, "tests/test_api.py", "-k", "weights_update"],
        env=PLUGIN_ENV,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert "1 passed" in completed.stdout


def test_assert_reaches(paper_rk3, simulate_scenario):
    assert_reaches(paper_rk3, tolerance=1e-5)
    stopped = simulate_scenario("singularity_crossing_undamped")
    with pytest.raises(AssertionError) as error:
        assert_reaches(stopped, tolerance=1e-3)
    message = str(error.value)
    assert "stopped early" in message and f"t = {stopped.final_time:.4g} s" in message, message
    target = np.asarray(stopped.scenario.motion.end_effector_target)
    distance = np.linalg.norm(stopped.final_task[:2] - target)
    assert f"end-effector position error at the final time t = 0.8627 s: {distance:.3g} m" in message, message
    assert "(tolerance 0.001)" in message
    # A run that ends, away from a target it cannot reach (the elbow held by its joint limit).
    held = simulate_scenario("joint_limits", overrides={"controller.solver": "dls"})
    with pytest.raises(AssertionError, match=r"ElbowAngle\(joint=2\) error at the final time t = 3 s is 0\.4"):
        assert_reaches(held, tolerance=1e-3)


def test_assert_nonholonomic(paper_rk3, simulate_scenario):
    assert_nonholonomic(paper_rk3, tolerance=1e-14)
    slippery = simulate_scenario("paper_multibody", **SLIPPERY)
    with pytest.raises(AssertionError) as error:
        assert_nonholonomic(slippery, tolerance=1e-3)
    message = str(error.value)
    assert (
        message.startswith("assert_nonholonomic: |rear-axle lateral speed| reached")
        and "tolerance 0.001 m/s" in message
    )
    value, time = _reported(message, "m/s")
    lateral = np.abs(slippery.signals["rear_axle_lateral_speed"][:, 0])
    np.testing.assert_allclose(value, lateral.max(), rtol=5e-3)  # printed to 3 digits
    np.testing.assert_allclose(time, slippery.times[np.argmax(lateral)], atol=1e-4)


def test_assert_within_limits(simulate_scenario, paper_rk3):
    for name in ("limits", "limits_qp", "joint_limits"):
        assert_within_limits(simulate_scenario(name))
    limited = simulate_scenario("limits")
    tighter = LimitsConfig(max_speed=0.25, max_steering_angle=0.3490658504, max_joint_rates=[4.0, 4.0])
    with pytest.raises(AssertionError) as error:
        assert_within_limits(limited, tighter)
    message = str(error.value)
    assert "speed |v| reached" in message and "above its limit 0.25 m/s" in message and "steering" not in message
    value, time = _reported(message, "m/s")
    speed = np.abs(limited.signals["command"][:, 0])
    np.testing.assert_allclose(value, speed.max(), rtol=1e-5)
    assert value <= 0.3 * (1 + 1e-9)  # within its own limit, beyond the tighter one
    np.testing.assert_allclose(time, limited.times[np.argmax(speed)], atol=1e-4)
    # The unlimited paper run against limits.yaml's limits: it starts at 27.8 deg of steering.
    with pytest.raises(
        AssertionError, match=r"steering angle \|gamma\| reached 0\.48\d+ rad at t = 0 s, above its limit"
    ):
        assert_within_limits(paper_rk3, load_scenario("limits").limits)
    with pytest.raises(ValueError, match="no limits"):
        assert_within_limits(paper_rk3)


def test_assert_no_slip(simulate_scenario, paper_rk3):
    assert_no_slip(simulate_scenario("paper_multibody"), ratio=0.005)
    slippery = simulate_scenario("paper_multibody", **SLIPPERY)
    with pytest.raises(AssertionError) as error:
        assert_no_slip(slippery, ratio=0.01)
    message = str(error.value)
    assert "rear-axle lateral / forward speed reached" in message and "above the allowed ratio 0.01" in message
    match = re.search(r"reached (\S+) at t = (\S+) s", message)
    largest = summarize(slippery)["multibody"]["max_rear_axle_lateral_slip_ratio"]
    np.testing.assert_allclose(float(match.group(1)), largest, rtol=5e-3)  # printed to 3 digits
    assert float(match.group(2)) >= 0.1  # judged after the rover settled on its wheels
    with pytest.raises(ValueError, match="needs a multibody run"):
        assert_no_slip(paper_rk3, ratio=0.01)


def test_overrides_are_checked_like_a_file(paper):
    assert with_overrides(paper, {"motion.duration": 2.0}).motion.duration == 2.0
    with pytest.raises(ScenarioError, match=r"^overrides: unknown key 'motion\.speed'"):
        with_overrides(paper, {"motion.speed": 2.0})
    with pytest.raises(ScenarioError, match=r"^motion\.duration: must be a finite number > 0"):
        with_overrides(paper, {"motion.duration": -2.0})


@pytest.mark.parametrize(
    ("duration", "message"),
    [
        (1e9, r"^log_period: 0\.01 s over duration 1e\+09 s logs 1e\+11 samples, more than 1e\+07"),
        (math.nan, r"^duration: must be a finite number > 0 s, got nan"),
        (-1.0, r"^duration: must be a finite number > 0 s"),
    ],
)
def test_a_duration_is_checked_like_the_command_lines(duration, message):
    """Refused before anything runs (1e9 s would log 1e11 samples, and run for days)."""
    with pytest.raises(ScenarioError, match=message):
        run_scenario("paper", duration=duration)
