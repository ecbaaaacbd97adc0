"""The multibody plant through the command line: outputs, Meshcat HTML in headless Chromium, compare, bad input."""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from roverarm_drake.run.results import read_trajectory_csv

from .conftest import SCENARIOS, assert_one_line_error
from .test_bad_input import assert_refused, run_main
from .test_cli import PAPER_COLUMNS, run_cli

MULTIBODY_YAML = (SCENARIOS / "paper_multibody.yaml").read_text()


def write_scenario(folder: Path, text: str) -> Path:
    path = folder / "scenario.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def multibody_outputs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("multibody")
    completed = run_cli(
        "simulate", "paper_multibody", "--plant", "multibody", "--duration", "0.5", "--out", str(folder / "out"),
        "--html", str(folder / "animation.html"), "--no-figures",
    )  # fmt: skip
    assert completed.returncode == 1, completed.stderr  # the motion lasts 2 s: targets not reached at 0.5 s
    return folder


def test_multibody_run_writes_the_kinematic_runs_columns(multibody_outputs):
    out = multibody_outputs / "out"
    assert (out / "trajectory.csv").read_text().splitlines()[0] == PAPER_COLUMNS
    columns = read_trajectory_csv(out / "trajectory.csv")
    np.testing.assert_allclose(columns["t"], np.arange(26) * 0.02, atol=1e-12)  # log_period 0.02 s
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plant"] == "multibody" and summary["completed"] and not summary["targets_reached"]
    assert summary["multibody"]["time_step"] == 0.001
    assert "name=multibody_rover_arm_plant" in (out / "diagram.dot").read_text()


def _headless_screenshot(chromium: str, page: Path, screenshot: Path, attempts: int = 3):
    """Headless Chromium's screenshot of ``page``. Now and then a headless start hangs (seen here
    twice in six full runs): each attempt gets a fresh profile and 60 s, and a hung attempt's whole
    process group (the browser and its renderer, GPU and utility processes) is killed before its
    profile is removed."""

    def attempt() -> subprocess.CompletedProcess:
        with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
            command = [
                chromium, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-dev-shm-usage", "--no-first-run", f"--user-data-dir={profile}",
                "--window-size=800,600", "--virtual-time-budget=5000", f"--screenshot={screenshot}",
                page.as_uri(),
            ]  # fmt: skip
            browser = subprocess.Popen(
                command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
            )
            try:
                stdout, stderr = browser.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(browser.pid, signal.SIGKILL)
                browser.communicate()
                raise
            finally:
                with contextlib.suppress(ProcessLookupError):  # a helper process left behind
                    os.killpg(browser.pid, signal.SIGKILL)
            return subprocess.CompletedProcess(command, browser.returncode, stdout, stderr)

    for _ in range(attempts - 1):
        try:
            return attempt()
        except subprocess.TimeoutExpired:
            continue
    return attempt()


@pytest.fixture(scope="module")
def diff_drive_outputs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("diff_drive_multibody")
    completed = run_cli(
        "simulate", "diff_drive_multibody", "--duration", "0.5", "--out", str(folder / "out"),
        "--html", str(folder / "animation.html"), "--no-figures",
    )  # fmt: skip
    assert completed.returncode == 1, completed.stderr  # the motion lasts 2 s: targets not reached at 0.5 s
    return folder


def test_diff_drive_multibody_run_writes_the_kinematic_diff_drive_columns(diff_drive_outputs):
    header = (diff_drive_outputs / "out" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert {"v", "omega", "omega_left", "omega_right"} <= set(header) and "gamma" not in header
    summary = json.loads((diff_drive_outputs / "out" / "summary.json").read_text())
    assert summary["plant"] == "multibody" and summary["completed"]
    columns = read_trajectory_csv(diff_drive_outputs / "out" / "trajectory.csv")
    assert np.max(np.abs(columns["omega_left"])) > 1.0  # measured wheel speeds: the wheels turned


@pytest.mark.parametrize("outputs", ["multibody_outputs", "diff_drive_outputs"])
def test_html_animation_is_self_contained_and_renders_in_headless_chromium(request, outputs):
    multibody_outputs = request.getfixturevalue(outputs)
    html = (multibody_outputs / "animation.html").read_text()
    assert "<html" in html.lower() and len(html) > 100_000  # the scene and the recording are embedded
    # Self-contained: no script or style is fetched from the network.
    assert not re.search(r"<script[^>]*\bsrc=", html, flags=re.I), "a script is loaded from elsewhere"
    assert not re.search(r"<link[^>]*\bhref=[\"']?(https?:)?//", html, flags=re.I), "a stylesheet is fetched"
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (.ci/run installs it)")
    screenshot = multibody_outputs / "screenshot.png"
    completed = _headless_screenshot(chromium, multibody_outputs / "animation.html", screenshot)
    assert completed.returncode == 0 and screenshot.exists(), completed.stderr[-2000:]
    from matplotlib.image import imread

    pixels = imread(screenshot)[..., :3]
    # Not blank: the ground, the sky and the orange chassis give many colours and a spread of brightness.
    assert pixels.std() > 0.02
    assert len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50
    orange = (pixels[..., 0] > 0.7) & (pixels[..., 1] > 0.4) & (pixels[..., 1] < 0.75) & (pixels[..., 2] < 0.35)
    assert orange.sum() > 100, "the chassis is not in view"
    red = (pixels[..., 0] > 0.6) & (pixels[..., 1] < 0.3) & (pixels[..., 2] < 0.3)
    assert red.sum() > 20, "the desired end-effector path (a red line) is not drawn"


@pytest.mark.parametrize("name", ["paper_multibody", "diff_drive_multibody"])
def test_compare_runs_both_plants_and_plots_them(tmp_path, name):
    completed = run_cli("compare", name, "--duration", "0.6", "--out", str(tmp_path))
    assert completed.returncode == 1, completed.stderr  # the motion lasts 2 s: targets not reached at 0.6 s
    headers = [
        (tmp_path / plant / "trajectory.csv").read_text().splitlines()[0] for plant in ("kinematic", "multibody")
    ]
    assert headers[0] == headers[1]
    assert (headers[0] == PAPER_COLUMNS) == (name == "paper_multibody")
    assert (tmp_path / "comparison.png").stat().st_size > 20_000
    table = (tmp_path / "comparison.md").read_text()
    assert "| | kinematic | multibody |" in table and "real-time factor" in table


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("chassis_mass: 1.0 ", "chassis_mass: 0.0 ", "multibody.chassis_mass"),
        ("wheel_mass: 0.05 ", "wheel_mass: -0.05 ", "multibody.wheel_mass"),
        ("friction: 1.0 ", "friction: 0.0 ", "multibody.friction"),
        ("time_step: 0.001 ", "time_step: 0.0 ", "multibody.time_step"),
        ("discrete_contact_approximation: sap", "discrete_contact_approximation: tamsi", "tamsi"),
        ("arm_gains: {p: 5.0, d: 0.2}", "arm_gains: {p: -5.0, d: 0.2}", "multibody.arm_gains.p"),
        ("arm_height: 0.09 ", "arm_height: 0.05 ", "multibody.arm_height"),
        ("wheel_radius: 0.03 ", "wheel_radius: 0.11 ", "multibody.wheel_radius"),
        ("tip_over_angle: 0.7853981634", "tip_over_angle: 0.7853981634\n  colour: red", "colour"),
    ],
)
def test_bad_multibody_input_is_one_line_and_loses_nothing(tmp_path, old, new, field):
    assert old in MULTIBODY_YAML, old
    scenario = write_scenario(tmp_path, MULTIBODY_YAML.replace(old, new, 1))
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("keep me\n")
    completed = run_cli(
        "simulate", str(scenario), "--plant", "multibody", "--out", str(out), "--html", str(out / "a.html")
    )
    assert_one_line_error(completed, field)
    assert sorted(path.name for path in out.iterdir()) == ["notes.txt"]


DIFF_DRIVE_YAML = (SCENARIOS / "diff_drive_multibody.yaml").read_text()


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("track_width: 0.3,", "track_width: 0.025,", "robot.drive.track_width"),
        ("caster_radius: 0.01 ", "caster_radius: 0.02 ", "multibody.caster_radius"),
        ("caster_offset: 0.12 ", "caster_offset: 0.05 ", "multibody.caster_offset"),
        ("arm_height: 0.12 ", "arm_height: 0.09 ", "multibody.arm_height"),
        ("chassis_mass: 1.0 ", "chassis_mass: -1.0 ", "multibody.chassis_mass"),
        ("wheel_mass: 0.05 ", "wheel_mass: 0.0 ", "multibody.wheel_mass"),
        ("arm_link_mass: 0.05 ", "arm_link_mass: 0.0 ", "multibody.arm_link_mass"),
        ("friction: 1.0 ", "friction: 0.0 ", "multibody.friction"),
        ("caster_friction: 0.01 ", "caster_friction: -0.01 ", "multibody.caster_friction"),
    ],
)
@pytest.mark.parametrize("command", ["simulate", "model", "compare"])
def test_bad_diff_drive_multibody_input_is_one_line_and_loses_nothing(tmp_path, capsys, old, new, field, command):
    assert old in DIFF_DRIVE_YAML, old
    _assert_refused_and_nothing_lost(tmp_path, capsys, DIFF_DRIVE_YAML.replace(old, new, 1), command, field)


def _assert_refused_and_nothing_lost(tmp_path, capsys, text: str, command: str, field: str) -> None:
    """``command`` on the scenario ``text`` is one line naming ``field``, and a file already in ``--out`` stays
    (the command line's ``main`` in this process: the refusals above run it in its own)."""
    scenario = write_scenario(tmp_path, text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("keep me\n")
    target = ["--out", str(out / "model.sdf")] if command == "model" else ["--out", str(out)]
    status, _, err = run_main([command, str(scenario), *target], capsys)
    assert_refused(status, err, field)
    assert sorted(path.name for path in out.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize(
    ("drive", "key", "field", "command"),
    [
        (
            "diff_drive",
            "wheel_radius: 0.05",
            "multibody.wheel_radius: does not apply to the DifferentialDrive",
            "model",
        ),
        ("diff_drive", "track_width: 0.3", "(its track_width is robot.drive.track_width)", "model"),
        ("diff_drive", "steering_gains: {p: 5.0, d: 0.1}", "multibody.steering_gains: does not apply", "compare"),
        ("diff_drive", "steering_knuckle_mass: 0.01", "multibody.steering_knuckle_mass", "simulate"),
        ("car", "caster_radius: 0.01", "multibody.caster_radius: does not apply to the Ackermann rover", "simulate"),
    ],
)
def test_a_multibody_key_of_another_drives_rover_is_refused(tmp_path, capsys, drive, key, field, command):
    """A key the scenario's rover does not use is refused at load, even at its value of the other rover."""
    text = DIFF_DRIVE_YAML if drive == "diff_drive" else MULTIBODY_YAML
    anchor = "\n  time_step: 0.001"
    assert anchor in text
    _assert_refused_and_nothing_lost(tmp_path, capsys, text.replace(anchor, f"\n  {key}{anchor}", 1), command, field)


def test_model_prints_either_rover():
    models = {name: run_cli("model", name) for name in ("paper_multibody", "diff_drive_multibody")}
    for completed in models.values():
        assert completed.returncode == 0, completed.stderr
    car, diff = models["paper_multibody"].stdout, models["diff_drive_multibody"].stdout
    assert "front_left_steering" in car and "caster_collision" not in car
    assert '<joint name="left_drive"' in diff and "caster_collision" in diff and "steering" not in diff


def test_html_needs_the_multibody_plant(tmp_path):
    completed = run_cli("simulate", "paper", "--out", str(tmp_path / "out"), "--html", str(tmp_path / "a.html"))
    assert completed.returncode == 2 and "--html" in completed.stderr
    assert not (tmp_path / "out").exists()


def test_a_rover_that_tips_over_stops_and_keeps_its_trajectory(tmp_path):
    """Two 3 kg links held out sideways on a 1 kg chassis: it rolls over within the first half second."""
    text = MULTIBODY_YAML.replace("arm_link_mass: 0.05", "arm_link_mass: 3.0")
    text = text.replace("[0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]", "[0.30, 0.15, 0.0, -1.3962634016, 0.0]")
    scenario = write_scenario(tmp_path, text)
    completed = run_cli(
        "simulate", str(scenario), "--plant", "multibody", "--out", str(tmp_path / "out"), "--no-figures"
    )
    assert completed.returncode == 1, completed.stderr
    assert "tipped over" in completed.stderr and "Traceback" not in completed.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["success"] is False and "tipped over" in summary["failure_reason"]
    assert "multibody.tip_over_angle" in summary["failure_reason"]
    assert 0.0 < summary["final_time"] < 1.0
    columns = read_trajectory_csv(tmp_path / "out" / "trajectory.csv")
    assert len(columns["t"]) > 1 and columns["t"][-1] <= summary["final_time"]
    assert np.all(np.isfinite(columns["x_f"]))
