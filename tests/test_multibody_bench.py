"""The bench's multibody targets: scored on synthetic figures (no timing is asserted)."""

from __future__ import annotations

import pytest

from roverarm_drake.apps.bench_report import multibody_targets


def _run(factor: float, step: float = 1e-3, success: bool = True) -> dict:
    return {"real_time_factor": {"median": factor}, "time_step": step, "success": success}


def _multibody(whole_ms: float, block_ms: float, fast: float, diff_drive: float) -> dict:
    return {
        **_run(5.2),
        "step_time": {"median": whole_ms},
        "plant_block": {"command": [0.05, 0.1], "simulated_time": 1.0, "step_time": {"median": block_ms}},
        "controller_1khz": _run(fast),
        "diff_drive": _run(diff_drive),
    }


@pytest.mark.parametrize(
    ("whole_ms", "block_ms", "fast", "diff_drive", "met"),
    [
        (0.125, 0.1, 5.0, 5.3, (True, True, True)),  # 1.25x exactly, 5x exactly
        (0.126, 0.1, 4.99, 6.0, (False, False, True)),
        (0.110, 0.1, 7.0, 4.2, (True, True, False)),
    ],
)
def test_multibody_targets_score_the_plant_block_ratio_and_both_real_time_factors(
    whole_ms, block_ms, fast, diff_drive, met
):
    targets = multibody_targets(_multibody(whole_ms, block_ms, fast, diff_drive))
    assert [target.name for target in targets] == [
        "multibody_overhead",
        "multibody_controller_1khz",
        "multibody_diff_drive",
    ]
    assert tuple(target.met for target in targets) == met
    assert targets[0].measured.startswith(f"{whole_ms / block_ms:.2f}x")


def test_a_run_at_another_step_or_failed_does_not_meet_its_real_time_target():
    data = _multibody(0.11, 0.1, 9.0, 9.0)
    data["controller_1khz"]["time_step"] = 2e-3
    data["diff_drive"]["success"] = False
    assert [target.met for target in multibody_targets(data)] == [True, False, False]


def test_an_older_bench_json_without_the_figures_has_no_such_targets():
    assert multibody_targets(_run(5.2)) == []


@pytest.mark.parametrize(("panda_ms", "success", "met"), [(0.3, True, True), (0.301, True, False), (0.2, False, False)])
def test_the_model_arm_run_is_scored_per_plant_step_against_the_paper_run(panda_ms, success, met):
    data = _multibody(0.15, 0.1, 6.0, 6.0)
    data["model_arm"] = {"scenario": "panda", "step_time": {"median": panda_ms}, "success": success}
    target = multibody_targets(data)[-1]
    assert target.name == "multibody_model_arm" and target.met is met  # at most 2x the paper run's 0.15 ms
    assert target.measured.startswith(f"{panda_ms / 0.15:.2f}x")


def test_a_model_arm_run_not_measured_says_why():
    data = _multibody(0.15, 0.1, 6.0, 6.0)
    data["model_arm"] = {"scenario": "panda", "skipped": "not measured: needs example-robot-data"}
    target = multibody_targets(data)[-1]
    assert target.met is None and target.measured == "not measured: needs example-robot-data"
