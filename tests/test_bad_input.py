"""Input that never crashes: bad files and bad arguments, by category, each refused in one line.

Every refusal: exit status 2, one line on stderr naming the field or argument (at most
about 400 characters, whatever the input held), no traceback, nothing written, and what
was in ``--out`` before is still there. The tables run ``main()`` in this process (a
traceback would fail the test as an exception); the few cases that need a process of their
own (a size limit on writes) run the CLI as a subprocess.
"""

from __future__ import annotations

import os
import re
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from roverarm_drake.apps.cli import main

from .conftest import SCENARIOS

#: Longest refusal line: every echoed value is capped at about 80 characters.
MAX_LINE = 400
PRIOR = {"trajectory.csv": "an earlier run\n", "notes.txt": "keep me\n"}


def run_main(args: list[str], capsys) -> tuple[int, str, str]:
    try:
        status = main(args)
    except SystemExit as exit:  # argparse
        status = exit.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def assert_refused(status: int, err: str, field: str) -> None:
    assert status == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err[:2000]
    assert field in lines[0], lines[0]
    assert len(lines[0]) <= MAX_LINE, f"{len(lines[0])} characters: {lines[0][:200]}"


def prior_out(tmp_path: Path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    for name, text in PRIOR.items():
        (out / name).write_text(text)
    return out


def assert_untouched(out: Path) -> None:
    assert sorted(path.name for path in out.iterdir()) == sorted(PRIOR)
    for name, text in PRIOR.items():
        assert (out / name).read_text() == text


@pytest.fixture(scope="module")
def paper_text() -> str:
    return (SCENARIOS / "paper.yaml").read_text()


SIMULATOR = """simulator_config:                # pydrake SimulatorConfig, as is
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true"""

ALIAS_BOMB = "".join(
    f"{name}: &{name} [{', '.join([f'*{previous}'] * 10)}]\n"
    for previous, name in zip("abcdefgh", "bcdefghi", strict=True)
)

# (id, edit of paper.yaml: (old, new) or a whole text, field named in the message)
BAD_FILES = [
    # The file itself.
    ("empty", "", "scenario: the file is empty"),
    ("only_a_comment", "# nothing here\n", "scenario: the file is empty"),
    ("binary", b"\x00\x01robot: 1\n", "binary"),
    ("not_utf8", ("(m)", "(m) \udce9"), "not UTF-8"),
    ("over_the_size_limit", "a: '" + "x" * 1_100_000 + "'\n", "more than the limit"),
    # YAML structure.
    ("invalid_yaml", "robot: [1, 2\n", "invalid YAML"),
    ("top_level_list", "- 1\n- 2\n", "scenario: expected a mapping"),
    ("duplicate_key", ("log_period: 0.01", "log_period: 0.01\nlog_period: 0.02"), "log_period: duplicate key"),
    ("duplicate_nested_key", ("  duration: 1.0", "  duration: 1.0\n  duration: 2.0"), "motion.duration: duplicate"),
    ("alias_bomb", "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + ALIAS_BOMB, "YAML values once aliases are expanded"),
    ("many_aliases", "a: &a 1\nb: [" + ", ".join(["*a"] * 150) + "]\n", "YAML aliases"),
    ("recursive_alias", "a: &a [*a]\n", "refers to itself"),
    ("deep_nesting", "a: " + "[" * 3000 + "]" * 3000 + "\n", "nested more than"),
    (
        "long_list",
        ("link_lengths: [0.10, 0.10]", "link_lengths: [" + ", ".join(["0.1"] * 120_000) + "]"),
        "link_lengths",
    ),
    ("key_not_a_name", ("log_period: 0.01", "log_period: 0.01\n1: 2"), "keys must be names"),
    # Schema: kinds and keys, with the field's path.
    (
        "motion_null",
        lambda text: re.sub(r"^motion:.*\n(  .*\n)+", "motion: null\n", text, flags=re.MULTILINE),
        "motion: must not be empty",
    ),
    (
        "extra_tasks_null",
        ("extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]", "extra_tasks: null"),
        "extra_tasks",
    ),
    (
        "phase_motion_null",
        ("log_period: 0.01", "log_period: 0.01\nphases: [{start_time: 1.0, motion: null}]"),
        "phases[0].motion",
    ),
    ("simulator_config_list", (SIMULATOR, "simulator_config: [1, 2]"), "simulator_config: expected a mapping"),
    ("max_step_size_word", ("max_step_size: 0.01", "max_step_size: fast"), "simulator_config.max_step_size"),
    ("simulator_config_typo", ("accuracy: 1.0e-6", "acuracy: 1.0e-6"), "simulator_config.acuracy: unknown key"),
    ("use_error_control_number", ("use_error_control: true", "use_error_control: 3"), "use_error_control"),
    ("long_string", ("log_period: 0.01", "log_period: 0.01\ncontroller: {solver: " + "x" * 500_000 + "}"), "solver"),
    ("long_key", ("log_period: 0.01", "log_period: 0.01\n" + "k" * 1000 + ": 1"), "unknown key"),
    # Values out of range.
    ("rover_length_overflow", ("rover_length: 0.20", "rover_length: 1e308"), "robot.rover_length"),
    ("integer_beyond_a_double", ("log_period: 0.01", "log_period: 1" + "0" * 400), "log_period: the integer"),
    (
        "integer_of_5000_digits",
        ("link_lengths: [0.10, 0.10]", "link_lengths: [0.10, 1" + "0" * 5000 + "]"),
        "robot.link_lengths[1]: the integer",
    ),
    ("huge_links", ("link_lengths: [0.10, 0.10]", "link_lengths: [1e300, 1e300]"), "robot.link_lengths"),
    ("tiny_links", ("link_lengths: [0.10, 0.10]", "link_lengths: [1e-300, 0.1]"), "robot.link_lengths"),
    ("huge_target", ("end_effector_target: [0.6518, 0.45]", "end_effector_target: [1e300, 0.45]"), "end_effector"),
    ("nan_weight", ("nonholonomic: 1.0", "nonholonomic: .nan"), "weights.nonholonomic"),
    (
        "heading_toward_p",
        (
            "[!RoverHeading {}, !ElbowAngle {joint: 2}]",
            "[!HeadingToward {target: [0.30, 0.15]}, !ElbowAngle {joint: 2}]",
        ),
        "extra_tasks[0]",
    ),
    ("motion_duration_1e-300", ("  duration: 1.0", "  duration: 1.0e-300"), "motion.duration"),
    ("start_time", ("accuracy: 1.0e-6", "accuracy: 1.0e-6\n  start_time: 1.0e300"), "simulator_config.start_time"),
    (
        "zero_jacobian_row",
        (
            "[!RoverHeading {}, !ElbowAngle {joint: 2}]",
            "[!JointLimitDistance {joint: 1, lower: -1e308, upper: 1e308}, !ElbowAngle {joint: 2}]",
        ),
        "initial_configuration",
    ),
    # Runs whose cost is absurd.
    (
        "realtime_rate_1e-300",
        ("accuracy: 1.0e-6", "accuracy: 1.0e-6\n  target_realtime_rate: 1.0e-300"),
        "simulator_config.target_realtime_rate",
    ),
    ("accuracy_1e-300", ("accuracy: 1.0e-6", "accuracy: 1.0e-300"), "simulator_config.accuracy"),
    ("stiff_gain", ("feedback_gains: [0.0, 0.1, 0.1,", "feedback_gains: [0.0, 1.0e6, 1.0e6,"), "feedback_gains"),
    (
        "euler_diverges",
        ("integration_scheme: runge_kutta3", "integration_scheme: explicit_euler"),
        None,  # with K = 1000 below
    ),
    (
        "euler_1e-8",
        ("max_step_size: 0.01", "max_step_size: 1.0e-8"),
        "simulator_config.max_step_size",
    ),
    ("log_period_1e-9", ("log_period: 0.01", "log_period: 1.0e-9"), "log_period"),
    ("sample_period_tiny", ("log_period: 0.01", "log_period: 0.01\ncontroller: {sample_period: 1.0e-12}"), "sample"),
]


def _bad_text(paper_text: str, case_id: str, edit) -> str | bytes:
    if case_id == "euler_diverges":
        text = paper_text.replace(*edit).replace("use_error_control: true", "use_error_control: false")
        return text.replace("feedback_gains: [0.0, 0.1, 0.1,", "feedback_gains: [0.0, 1000.0, 1000.0,")
    if callable(edit):
        return edit(paper_text)
    if isinstance(edit, tuple):
        old, new = edit
        assert old in paper_text, old
        return paper_text.replace(old, new, 1)
    return edit


@pytest.mark.parametrize(("case_id", "edit", "field"), BAD_FILES, ids=[case[0] for case in BAD_FILES])
def test_a_bad_file_is_refused_in_one_line_and_loses_nothing(paper_text, tmp_path, capsys, case_id, edit, field):
    text = _bad_text(paper_text, case_id, edit)
    scenario = tmp_path / "bad.yaml"
    if isinstance(text, bytes):
        scenario.write_bytes(text)
    else:
        scenario.write_bytes(text.encode("utf-8", errors="surrogateescape"))
    out = prior_out(tmp_path)
    status, _, err = run_main(["simulate", str(scenario), "--out", str(out), "--no-figures"], capsys)
    assert_refused(status, err, field or "feedback_gains")
    assert_untouched(out)


def test_a_folder_a_fifo_and_a_missing_file_are_called_what_they_are(tmp_path, capsys):
    out = prior_out(tmp_path)
    folder = tmp_path / "folder.yaml"
    folder.mkdir()
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    for path, words in ((folder, "is a folder"), (fifo, "not a regular file"), (tmp_path / "no.yaml", "no such file")):
        status, _, err = run_main(["simulate", str(path), "--out", str(out)], capsys)
        assert_refused(status, err, words)
    assert_untouched(out)


def _too_long(tmp_path: Path) -> str:
    return str(tmp_path / ("a" * 300))


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["simulate", "paper", "--out", ""], "--out: must not be empty"),
        (["simulate", "", "--out", "{out}"], "scenario: empty name"),
        (["simulate", "paper", "--out", "{out}", "--duration", "1e9"], "--duration"),
        (["simulate", "paper", "--out", "{out}", "--duration", "nan"], "--duration"),
        (["simulate", "paper", "--out", "{out}", "--progress-after", "-1"], "--progress-after"),
        (["simulate", "paper", "--out", "{file}"], "--out"),
        (["simulate", "paper", "--out", "{file}/sub"], "--out"),
        (["simulate", "paper", "--out", "{long}"], "File name too long"),
        (["simulate", "paper", "--out", "{out}", "--plant", "multibody", "--html", ""], "--html: must not be empty"),
        (["simulate", "paper", "--out", "{out}", "--plant", "multibody", "--html", "{out}"], "--html"),
        (["compare", "paper", "--out", ""], "--out: must not be empty"),
        (["bench", "--out", ""], "--out: must not be empty"),
        (["diagrams", "--out", ""], "--out: must not be empty"),
        (["model", "paper", "--out", ""], "--out: must not be empty"),
        (["sweep", "{spec}", "--out", ""], "--out: must not be empty"),
        (["sweep", "{spec}", "--out", "{file}/sub"], "--out: "),
        (["model", "paper", "--out", "{file}/model.sdf"], "--out"),
        (["model", "paper", "--out", "{out}"], "is a folder"),
        (["model", "paper", "--out", "{long}/model.sdf"], "File name too long"),
        (["model", "paper", "--out", "/dev/full"], "--out: '/dev/full' is not a regular file"),
        (["simulate", "paper", "--out", "/dev/null"], "--out: '/dev/null' exists and is not a folder"),
        # Usage errors of the parser itself: one line too, not the whole usage text.
        (["simulate", "paper", "--out", "{out}", "--duration", "abc"], "argument --duration: invalid float value"),
        (["simulate", "paper", "--out", "{out}", "--plant", "foo"], "argument --plant: invalid choice: 'foo'"),
        (["simulate", "paper"], "required: --out"),
        (["sweep"], "required: spec, --out"),
        (["nonsense"], "invalid choice: 'nonsense'"),
        (["simulate", "paper", "--out", "{out}", "--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_a_bad_argument_is_refused_in_one_line_and_loses_nothing(tmp_path, capsys, args, field):
    out = prior_out(tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder\n")
    spec = SCENARIOS.parent / "sweeps" / "reaching_success.yaml"
    names = {"out": str(out), "file": str(blocker), "long": _too_long(tmp_path), "spec": str(spec)}
    status, _, err = run_main([arg.format(**names) for arg in args], capsys)
    assert_refused(status, err, field)
    assert_untouched(out)
    assert blocker.read_text() == "not a folder\n"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["a_file", "out"]


@pytest.mark.skipif(not Path("/sys/kernel").is_dir(), reason="needs /sys")
def test_out_under_sys_is_refused(tmp_path, capsys):
    status, _, err = run_main(["simulate", "paper", "--out", "/sys/kernel/roverarm_out", "--no-figures"], capsys)
    assert_refused(status, err, "--out")
    assert not Path("/sys/kernel/roverarm_out").exists()


def test_a_builtin_name_wins_over_a_folder_of_that_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").mkdir()
    status, out, err = run_main(["simulate", "paper", "--out", "o", "--no-figures", "--duration", "1.05"], capsys)
    assert status == 0, err
    assert "the built-in 'paper'" in out
    assert (tmp_path / "o" / "summary.json").is_file()
    status, _, err = run_main(["simulate", "./paper", "--out", "o2"], capsys)
    assert_refused(status, err, "is a folder")
    assert not (tmp_path / "o2").exists()


def test_a_failing_write_is_one_line_naming_out_and_keeps_the_earlier_set(tmp_path):
    """Writes over 20 kB fail (RLIMIT_FSIZE, as on a full disk): nothing of the new set lands in --out."""
    out = prior_out(tmp_path)

    def limit_file_size() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    completed = subprocess.run(
        [sys.executable, "-m", "roverarm_drake", "simulate", "paper", "--out", str(out), "--no-figures"],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=limit_file_size,
    )
    assert completed.returncode == 2, completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and "File too large" in lines[0], completed.stderr
    assert_untouched(out)
