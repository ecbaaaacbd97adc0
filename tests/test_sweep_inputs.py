"""Sweep specs refused at load, before any cluster starts; the plant a sweep reports is the one its runs drove."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from roverarm_drake.apps.study.reaching import MAX_DRAWS, reaching_task_at
from roverarm_drake.apps.study.report import summary_markdown
from roverarm_drake.apps.study.runner import run_sample
from roverarm_drake.apps.study.spec import SpecError, parse_spec
from roverarm_drake.scenario.schema import ScenarioError

from .conftest import REPO, assert_one_line_error

ENVIRONMENT = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
PAPER = (REPO / "roverarm_drake" / "scenarios" / "paper.yaml").read_text()
REACHING = "generator: reaching\nsamples: 2\n"


def _sweep(spec: Path, out: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "roverarm_drake", "sweep", str(spec), "--out", str(out), "--workers", "1"],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=ENVIRONMENT,
    )


# The reaching generator's settings that refuse every draw: refused at load, naming the spec's key.
REACHING_CASES = [
    ("reaching: {motion_duration: 0}", "reaching.motion_duration: must be a finite number > 0"),
    ("reaching: {motion_duration: .nan}", "reaching.motion_duration: must be a finite number > 0"),
    ("reaching: {feedback_gain: -1}", "reaching.feedback_gain: entries must be >= 0"),
    ("reaching: {feedback_gain: 1.0e9}", "reaching.feedback_gain: max K * simulator_config.max_step_size"),
    ("reaching: {log_period: 0}", "reaching.log_period: must be a finite number > 0"),
    ("reaching: {log_period: 1.0e-9}", "reaching.log_period: must be at least 1e-06 s"),
    ("reaching: {time_scaling: cubic}", "reaching.time_scaling: 'cubic' is not one of linear, quintic"),
    ("reaching: {sample_period: -0.1}", "reaching.sample_period: must be a finite number > 0"),
    ("simulation_duration: 1.0e-9", "simulation_duration: must be at least 1e-06 s"),
    ("simulation_duration: 0.01", "reaching.log_period: must not exceed simulation_duration (0.01 s)"),
]


@pytest.mark.parametrize(("setting", "message"), REACHING_CASES, ids=[c[0] for c in REACHING_CASES])
def test_reaching_settings_that_refuse_every_draw_are_refused_at_load(setting, message):
    with pytest.raises(SpecError) as caught:
        parse_spec(REACHING + setting + "\n")
    assert str(caught.value).startswith(message) and "\n" not in str(caught.value)


def test_a_reaching_task_whose_every_draw_is_refused_stops_after_a_bounded_number():
    with pytest.raises(ScenarioError, match=rf"motion\.duration: .*each of the {MAX_DRAWS} draws of reaching task 5"):
        reaching_task_at(0, 5, 3.0, motion_duration=0.0)


def _bases(folder: Path) -> dict[str, str]:
    """Bases that can never run, as files in ``folder``: name -> the ``base:`` line."""
    (folder / "list.yaml").write_text("- 1\n- 2\n")
    (folder / "tag.yaml").write_text(PAPER.replace("extra_tasks: [", "extra_tasks: [!NoSuchTask {}, ", 1))
    (folder / "invalid.yaml").write_text(PAPER.replace("log_period: 0.01", "log_period: -1"))
    assert "extra_tasks: [" in PAPER and "log_period: 0.01" in PAPER
    return {
        "passwd": "base: /etc/passwd",
        "itself": "base: spec.yaml",
        "list": "base: list.yaml",
        "unknown_tag": "base: tag.yaml",
        "invalid": "base: invalid.yaml",
    }


BAD_BASES = {
    "passwd": "base: scenario: expected a mapping of keys, got str",
    "itself": "base: base: unknown key",
    "list": "base: scenario: expected a mapping of keys, got list",
    "unknown_tag": "base: extra_tasks",
    "invalid": "base: log_period: must be a finite number > 0",
}


@pytest.mark.parametrize("name", sorted(BAD_BASES))
def test_a_base_that_can_never_run_is_refused_at_load(name, tmp_path):
    line = _bases(tmp_path)[name]
    spec = tmp_path / "spec.yaml"
    spec.write_text(f"{line}\nsamples: 2\n")
    from roverarm_drake.apps.study.spec import load_spec

    with pytest.raises(SpecError) as caught:
        load_spec(spec)
    assert str(caught.value).startswith(BAD_BASES[name]) and "\n" not in str(caught.value), str(caught.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "base: paper\nsamples: 2\nvary:\n  limits.max_joint_rates: {uniform: [0.1, 0.2]}\n",
            "vary.limits.max_joint_rates.uniform: the base sets no list",
        ),
        (
            "base: paper\nsamples: 2\nvariants:\n  a: {}\n  b: {controller.solver: nope}\n",
            "variants.b: controller.solver",
        ),
        (
            "base: paper\nsamples: 1\nvary:\n  plant: {choice: [kinematic, multibody]}\n",
            "vary.plant: the plant of every",
        ),
        ("base: paper\nsamples: 1\nvariants:\n  a: {plant: multibody}\n", "variants.a.plant: the plant of every"),
    ],
    ids=["uniform_of_an_unset_list", "variant_that_never_validates", "varied_plant", "variant_plant"],
)
def test_draws_and_variants_that_can_never_run_are_refused_at_load(text, message):
    with pytest.raises(SpecError) as caught:
        parse_spec(text)
    assert str(caught.value).startswith(message) and "\n" not in str(caught.value), str(caught.value)


def test_draws_that_make_some_runs_invalid_are_still_a_sweep():
    # A steering limit of 2 rad is refused by the scenario check: those runs are rows of kind invalid.
    spec = parse_spec("base: paper\nsamples: 2\nvary:\n  limits.max_steering_angle: {choice: [2.0]}\n")
    assert run_sample(spec, 0, "base")["failure_kind"] == "invalid"


@pytest.mark.parametrize(
    ("setting", "field"),
    [
        ("base: /etc/passwd\nsamples: 2\n", "base: scenario: expected a mapping"),
        (REACHING + "reaching: {motion_duration: 0}\n", "reaching.motion_duration"),
        ("base: paper\nsamples: 1\nvary:\n  plant: {choice: [kinematic, multibody]}\n", "vary.plant"),
    ],
    ids=["passwd", "reaching_motion_duration", "varied_plant"],
)
def test_the_sweep_command_refuses_them_with_one_line_before_any_cluster(setting, field, tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(setting)
    completed = _sweep(spec, tmp_path / "out")
    assert_one_line_error(completed, field)
    assert not (tmp_path / "out").exists()
    assert "Dask workers" not in completed.stderr


def _multibody_base(folder: Path) -> Path:
    """``paper_multibody`` (``plant: multibody``) as a file."""
    text = (REPO / "roverarm_drake" / "scenarios" / "paper_multibody.yaml").read_text()
    assert "plant: multibody" in text
    base = folder / "mb.yaml"
    base.write_text(text)
    return base


@pytest.mark.parametrize("plant", [None, "kinematic", "multibody"])
def test_the_plant_a_sweep_reports_is_the_plant_its_runs_drove(plant, tmp_path):
    base = _multibody_base(tmp_path)
    spec = parse_spec(
        f"base: {base.name}\nsamples: 1\nsimulation_duration: 0.1\n" + (f"plant: {plant}\n" if plant else ""),
        tmp_path,
    )
    ran = plant or "multibody"  # without a plant of its own, the spec takes the base's
    assert spec.plant == ran
    row = run_sample(spec, 0, "base")
    assert row["failure_kind"] in (None, "not reached"), row["failure_message"]
    # Only the multibody plant has a rear axle that slips.
    assert (row["max_slip_ratio"] is not None) == (ran == "multibody")
    assert f", {ran} plant," in summary_markdown(spec, [row], [], {})


def _million_run_grid(folder: Path) -> Path:
    """A 1000 x 1000 grid over ``paper`` for 0.05 s: 1e6 runs."""
    speeds = ", ".join(str(k / 1000) for k in range(1, 1001))
    accuracies = ", ".join(f"{k}.0e-9" for k in range(1, 1001))
    spec = folder / "million.yaml"
    spec.write_text(
        f"base: paper\nsamples: 1\nsimulation_duration: 0.05\nvary:\n  limits.max_speed: {{grid: [{speeds}]}}\n"
        f"  simulator_config.accuracy: {{grid: [{accuracies}]}}\n"
    )
    return spec


def _fake_run_on_worker(spec, batch, budget):
    return [({"sample": sample, "variant": variant, "success": True}, 0, False) for sample, variant in batch]


def test_a_million_run_sweep_sends_its_runs_as_they_are_taken(tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    from roverarm_drake.apps.study import engine
    from roverarm_drake.apps.study.spec import load_spec

    spec = load_spec(_million_run_grid(tmp_path))
    assert spec.num_runs == 1_000_000
    monkeypatch.setattr(engine, "run_on_worker", _fake_run_on_worker)
    taken = []
    runs = engine.pending_runs(spec, set())
    cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None)
    with cluster, Client(cluster) as client:
        sent = []
        submit = client.submit
        monkeypatch.setattr(client, "submit", lambda *a, **k: sent.append(a[2]) or submit(*a, **k))
        rows = engine.completed_rows(client, spec, (taken.append(r) or r for r in runs), engine.Recycling(1e12), 10**6)
        first = [next(rows) for _ in range(20)]
        rows.close()
    window = engine.IN_FLIGHT_PER_THREAD * engine.THREADS_PER_WORKER
    # The runs are read as batches are sent: a window of batches plus one per finished batch, not a million.
    assert len(sent) <= window + 20
    assert len(taken) == sum(len(batch) for batch in sent) <= engine.MAX_BATCH * (window + 20)
    assert [(row["sample"], row["variant"]) for row in first] == [(k, "base") for k in range(20)]


def _stored_rows(folder: Path) -> int:
    """Rows a running sweep has stored (0 before its database has its table)."""
    try:
        with contextlib.closing(sqlite3.connect(f"file:{folder / 'sweep.sqlite'}?mode=ro", uri=True)) as connection:
            return connection.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:  # no file yet, or its tables not yet
        return 0


def test_a_million_run_sweep_stores_rows_at_once_in_bounded_memory_and_stops_on_ctrl_c(tmp_path):
    folder = tmp_path / "out"
    command = [sys.executable, "-m", "roverarm_drake", "sweep", str(_million_run_grid(tmp_path)), "--out", str(folder)]
    process = subprocess.Popen(
        [*command, "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=ENVIRONMENT,
        # A suite started in the background inherits SIGINT ignored; the sweep's user has it on.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        first = process.stderr.readline()  # written once the cluster is up, before the first run is sent
        assert "1000000 runs on 1 Dask workers" in first, first
        deadline = time.monotonic() + 60
        # Rows from the workers (beyond the one run here to measure the cost): the runs have started.
        while _stored_rows(folder) < 20 and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _stored_rows(folder) >= 20, "no rows: the sweep did not start its runs"
        # Its runs are sent as they are taken: the sweep's process holds a window of them, not a million.
        assert psutil.Process(process.pid).memory_info().rss < 600 * 2**20
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=60) == 130
        rest = process.stderr.read()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        process.stderr.close()
    assert "Traceback" not in rest and "Exception" not in rest, rest[-2000:]
    assert "interrupted by SIGINT" in rest.strip().splitlines()[-1]


def test_a_sweep_states_its_expected_cost_before_it_starts_and_resumes_from_stored_costs(tmp_path):
    spec, folder = tmp_path / "spec.yaml", tmp_path / "out"
    text = "base: paper\nsamples: 2\nsimulation_duration: 0.5\nvariants:\n  dls: {}\n  qp: {controller.solver: qp}\n"
    spec.write_text(text)
    completed = _sweep(spec, folder, timeout=180)
    assert completed.returncode == 0, completed.stderr
    lines = completed.stderr.splitlines()
    # Sample 0 of each variant runs here to measure it (and is stored): the rest is left.
    assert lines[1].startswith("expected: 2 runs left, about ") and "on 1 workers" in lines[1], lines[:3]
    assert re.search(r"\(dls [0-9.e-]+ s, qp [0-9.e-]+ s; from its stored runs, else its sample 0 run here\)", lines[1])
    assert "4 runs stored now, 0 before" in completed.stdout
    # Raising samples: the estimate comes from the stored runs; nothing is run here.
    spec.write_text(text.replace("samples: 2", "samples: 3"))
    completed = _sweep(spec, folder, timeout=180)
    assert completed.returncode == 0, completed.stderr
    assert completed.stderr.splitlines()[1].startswith("expected: 2 runs left, about ")
    assert "2 runs stored now, 4 before" in completed.stdout
