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

from roverarm_drake.run.results import summarize
from roverarm_drake.scenario.schema import LimitsConfig, ScenarioError, load_scenario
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


#: The runs that each limit is checked on: the paper's car-like rover and the differential drive (its
#: turn in place for a joint that moves below its start).
LIMIT_RUNS = {"car-like": "paper", "differential": "diff_drive", "differential, turning in place": "turn_in_place"}


def _moving_joint(result, name: str) -> int:
    """The joint that moves furthest up (``joint_upper``) or down (``joint_lower``) from its start."""
    theta = result.signals["configuration"][:, 3:]
    travel = theta - theta[0] if name == "joint_upper" else theta[0] - theta
    return int(np.argmax(travel.max(axis=0)))


def _observed(result, name: str) -> tuple[str, np.ndarray]:
    """The quantity a limit bounds, per sample, from the logged signals, and how a failure names it."""
    command, theta = result.signals["command"], result.signals["configuration"][:, 3:]
    if name == "max_speed":
        return r"speed \|v\|", np.abs(command[:, 0])
    if name == "max_steering_angle":
        return r"steering angle \|gamma\|", np.abs(command[:, 1])
    if name == "max_yaw_rate":
        return r"yaw rate \|omega\|", np.abs(command[:, 1])
    if name == "max_wheel_speed":  # the kinematic plant's wheel speeds, those of the command
        return r"(left|right) wheel speed \(commanded\)", np.abs(result.signals["wheel_speeds"]).max(axis=1)
    if name == "max_joint_rates":
        return r"joint rate \|thetadot_1\|", np.abs(command[:, 2])
    joint = _moving_joint(result, name)
    return rf"joint angle theta_{joint + 1}", theta[:, joint]


@pytest.mark.parametrize(
    ("run", "name"),
    [
        ("car-like", "max_speed"),
        ("car-like", "max_steering_angle"),
        ("car-like", "max_joint_rates"),
        ("car-like", "joint_upper"),
        ("car-like", "joint_lower"),
        ("differential", "max_speed"),
        ("differential", "max_yaw_rate"),
        ("differential", "max_wheel_speed"),
        ("differential", "max_joint_rates"),
        ("differential", "joint_upper"),
        ("differential, turning in place", "joint_lower"),
    ],
)
def test_assert_within_limits_fails_on_each_limit_of_each_drive(simulate_scenario, run, name):
    """A limit halfway into what the run reached fails, naming it; the same limit just past it passes."""
    result = simulate_scenario(LIMIT_RUNS[run])
    label, values = _observed(result, name)
    start = result.signals["configuration"][0, 3:]
    if name.startswith("joint_"):
        joint = _moving_joint(result, name)
        extreme = values.max() if name == "joint_upper" else values.min()
        assert abs(extreme - start[joint]) > 0.1, "the joint must move toward the limit"
        wide = [math.pi if name == "joint_upper" else -math.pi] * len(start)
        tight, loose = list(wide), list(wide)
        tight[joint] = 0.5 * (start[joint] + extreme)
        loose[joint] = extreme + (1e-3 if name == "joint_upper" else -1e-3)
        tight_limits, loose_limits = LimitsConfig(**{name: tight}), LimitsConfig(**{name: loose})
        bound = tight[joint]
    else:
        largest = values.max()
        assert largest > 0.05, "the quantity must move"
        size = len(start) if name == "max_joint_rates" else None
        bound = 0.5 * largest
        tight_limits = LimitsConfig(**{name: [bound] * size if size else bound})
        loose = 1.001 * largest
        loose_limits = LimitsConfig(**{name: [loose] * size if size else loose})
    with pytest.raises(AssertionError) as error:
        assert_within_limits(result, tight_limits)
    message = str(error.value)
    assert re.search(rf"{label} reached \S+ \S+ at t = \S+ s, (above|below) its limit {bound:.6g}", message), message
    reported = [float(value) for value in re.findall(r"reached (\S+) ", message)]  # both wheels may exceed
    worst, extreme = (min, values.min()) if name == "joint_lower" else (max, values.max())
    np.testing.assert_allclose(worst(reported), extreme, rtol=1e-5)  # printed to 6 digits
    assert_within_limits(result, loose_limits)


def test_the_issues_yaw_rate_and_wheel_speed_limits_fail(simulate_scenario):
    """A differential-drive run that reaches 0.52 rad/s of yaw rate and 42 rad/s of wheel speed."""
    result = simulate_scenario("diff_drive")
    with pytest.raises(AssertionError, match=r"yaw rate \|omega\| reached 0\.52\d+ rad/s .* above its limit 0\.01"):
        assert_within_limits(result, LimitsConfig(max_yaw_rate=0.01))
    with pytest.raises(AssertionError, match=r"wheel speed \(commanded\) reached 4\d\.\d+ rad/s .* limit 0\.1 "):
        assert_within_limits(result, LimitsConfig(max_wheel_speed=0.1))
    with pytest.raises(ValueError, match=r"limits\.max_yaw_rate: does not belong to a car-like rover"):
        assert_within_limits(simulate_scenario("paper"), LimitsConfig(max_yaw_rate=0.01))


@pytest.mark.parametrize(
    ("tolerance", "error", "message"),
    [
        (True, TypeError, r"assert_reaches: tolerance must be a number, got True"),
        (None, TypeError, r"assert_reaches: tolerance must be a number, got None"),
        ("1e-3", TypeError, r"assert_reaches: tolerance must be a number"),
        (math.nan, ValueError, r"assert_reaches: tolerance must be a finite number >= 0, got nan"),
        (math.inf, ValueError, r"assert_reaches: tolerance must be a finite number >= 0, got inf"),
        (-1e-3, ValueError, r"assert_reaches: tolerance must be a finite number >= 0, got -0\.001"),
    ],
)
def test_assert_reaches_refuses_a_tolerance_that_is_not_one(simulate_scenario, tolerance, error, message):
    """``tolerance=True`` once passed the undamped crossing, which stops early, far from its target."""
    stopped = simulate_scenario("singularity_crossing_undamped")
    with pytest.raises(error, match=message):
        assert_reaches(stopped, tolerance=tolerance)


def test_every_assertion_refuses_a_boolean_tolerance(paper_rk3):
    for check, keyword in (
        (assert_nonholonomic, "tolerance"),
        (assert_within_limits, "tolerance"),
        (assert_no_slip, "ratio"),
    ):
        with pytest.raises(TypeError, match=rf"^{check.__name__}: {keyword} must be a number, got True"):
            check(paper_rk3, **{keyword: True})


FAILING_USER_TEST = """
from roverarm_drake.scenario.schema import LimitsConfig
from roverarm_drake.testing import assert_within_limits


def test_the_speed(simulate_scenario):
    result = simulate_scenario("diff_drive", duration=0.5)
    assert_within_limits(result, LimitsConfig(max_speed=0.01))  # the user's line
"""


def test_a_failed_assertion_shows_the_users_line_and_the_message_only(tmp_path):
    (tmp_path / "test_user.py").write_text(FAILING_USER_TEST)
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    completed = subprocess.run(
        PYTEST_WITH_THE_PLUGIN, env=PLUGIN_ENV, cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    output = completed.stdout
    assert completed.returncode == 1 and "1 failed" in output, output + completed.stderr
    assert "assert_within_limits(result, LimitsConfig(max_speed=0.01))  # the user's line" in output, output
    assert "AssertionError: assert_within_limits: speed |v| reached" in output, output
    # None of the plugin's own source: its lines, its checks, its file.
    for text in ("failures.append", "raise AssertionError", "roverarm_drake/testing.py", "__tracebackhide__"):
        assert text not in output, output
    assert len(output.splitlines()) <= 25, output
