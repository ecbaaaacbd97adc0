"""The spatial reaching generator and a small study of each kind (TIAGo; a Panda on each drive), whose tables
are checked against the stored rows."""

from __future__ import annotations

import math
import re
from collections import Counter

import numpy as np
import pytest

from roverarm_drake.apps.study import spatial_reaching
from roverarm_drake.apps.study.report import summary_markdown
from roverarm_drake.apps.study.runner import run_sample
from roverarm_drake.apps.study.spec import SpecError, parse_spec
from roverarm_drake.apps.study.store import SweepStore
from roverarm_drake.scenario.schema import resolve_scenario_path

from .conftest import missing_model_packages

pytestmark = pytest.mark.skipif(
    bool(missing_model_packages(resolve_scenario_path("tiago_reach"))),
    reason="needs example-robot-data (pip install '.[robots]')",
)

#: Short runs (1 s motions of a base within 0.3 m, 1.5 s simulated), so that tens of them cost a few seconds:
#: some reach and some do not, so that the table's counts and failures are not vacuous.
SHORT = """
spatial_reaching: {{robot: {robot}, base_radius: 0.3, motion_duration: 1.0}}
generator: spatial_reaching
samples: {samples}
seed: 0
plant: kinematic
tolerance: 0.02
simulation_duration: 1.5
strict_tolerance: 1.0e-3
judged: end_effector
hold_time: 0.1
no_progress_time: 0.3
max_steps: 1000
variants:
{variants}
"""
TIAGO = SHORT.format(
    robot="tiago_reach",
    samples=10,
    variants="  tip_only: {}\n  tip_only_qp_limits: {controller.solver: qp, weights.nonholonomic: 1.0}",
)
PANDA = SHORT.format(
    robot="panda_on_rover",
    samples=10,
    variants="  tip_only_qp_limits: {}\n"
    "  diff_drive_tip_only_qp_limits: {spatial_reaching.robot: panda_on_diff_drive_multibody, controller.solver: qp}",
)


def _wilson(successes: int, runs: int) -> tuple[float, float]:
    """The 95 % Wilson score interval, by its formula."""
    z, p = 1.959963984540054, successes / runs
    centre, half = p + z * z / (2 * runs), z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs))
    scale = 1 + z * z / runs
    return (centre - half) / scale, (centre + half) / scale


def test_a_task_is_the_tip_pose_of_a_random_configuration_within_the_limits_and_the_disc():
    text = resolve_scenario_path("tiago_reach").read_text()
    model = spatial_reaching._robot_of(text)
    lower, upper = model.low - spatial_reaching.JOINT_MARGIN, model.high + spatial_reaching.JOINT_MARGIN
    # TIAGo's torso lift 0..0.35 m and arm_1_joint 0.07..2.68 rad (tiago_no_hand.urdf), to the file's digits.
    np.testing.assert_allclose([lower[0], upper[0]], [0.0, 0.35], rtol=0, atol=1e-9)
    for index in range(6):
        task, scenario_text = spatial_reaching.spatial_task_at(text, 3, index, 1.2)
        again = spatial_reaching.spatial_task_at.__wrapped__(text, 3, index, 1.2)
        assert again == (task, scenario_text)  # seeded: the same task from the same seed and index
        start, goal = np.asarray(task.initial_configuration), np.asarray(task.target_configuration)
        assert np.all(start[:3] == 0.0) and math.hypot(goal[0], goal[1]) <= 1.2
        for q in (start, goal):
            assert np.all(q[3:] >= model.low) and np.all(q[3:] <= model.high)
        # The target is the tip pose at the goal configuration: the same kinematics, to rounding (1e-12 m, rad).
        np.testing.assert_allclose(task.target, spatial_reaching._tip_pose(model.robot, goal), rtol=0, atol=1e-12)
        assert task.target[2] >= spatial_reaching.MIN_TIP_HEIGHT
        assert np.linalg.norm(task.target[3:]) <= math.pi - spatial_reaching.ROTATION_MARGIN
    other = spatial_reaching.spatial_task_at(text, 4, 0, 1.2)[0]
    assert other.target != spatial_reaching.spatial_task_at(text, 3, 0, 1.2)[0].target


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("robot: tiago_reach,", "robot: paper,", "spatial_reaching.robot"),
        ("robot: tiago_reach,", "robot: no_such_robot,", "spatial_reaching.robot"),
        ("base_radius: 0.3", "base_radius: -1.0", "spatial_reaching.base_radius"),
        ("base_radius: 0.3", "radius: 0.3", "spatial_reaching.radius"),
        ("generator: spatial_reaching", "generator: reaching", "spatial_reaching"),
        ("tip_only: {}", "tip_only: {spatial_reaching.base_radius: 1.0}", "variants.tip_only"),
    ],
)
def test_bad_spatial_settings_are_refused_in_one_line(old, new, field):
    assert old in TIAGO
    with pytest.raises(SpecError) as refused:
        parse_spec(TIAGO.replace(old, new))
    message = str(refused.value)
    assert message.startswith(field) and "\n" not in message, message


def _table_rows(markdown: str) -> dict[str, list[str]]:
    """The cells of the summary's first table, by variant."""
    table = markdown.split("\n\n")[1]
    return {
        cells[0]: cells
        for cells in ([c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:])
    }


@pytest.mark.parametrize("spec_text", [TIAGO, PANDA], ids=["tiago", "panda_on_each_drive"])
def test_a_small_study_s_table_is_its_stored_rows(spec_text, tmp_path):
    spec = parse_spec(spec_text)
    store = SweepStore(tmp_path, spec.fingerprint(), spec_text)
    for sample in range(spec.num_samples):
        for variant in spec.variants:
            store.add(run_sample(spec, sample, variant))
    rows = store.rows()
    assert len(rows) == spec.num_runs
    table = _table_rows(summary_markdown(spec, rows, [], {}))
    reached_somewhere = failed_somewhere = False
    for variant in spec.variants:
        mine = [r for r in rows if r["variant"] == variant]
        successes = sum(bool(r["success"]) for r in mine)
        reached_somewhere |= successes > 0
        failed_somewhere |= successes < len(mine)
        low, high = _wilson(successes, len(mine))
        cells = table[variant]
        assert cells[1:3] == [str(len(mine)), str(successes)]
        # The rate and its interval as the table prints them (to 0.1 %).
        assert cells[3] == f"{successes / len(mine):.1%} ({low:.1%}-{high:.1%})"
        failures = Counter(r["failure_kind"] for r in mine if not r["success"])
        listed = dict(re.findall(r"([^;:]+): (\d+)", cells[6]))
        assert {kind.strip(): int(count) for kind, count in listed.items()} == dict(failures)
        # A success is the tip within 2 cm and 0.02 rad at its end; the strict one within 1 mm and 1 mrad.
        for r in mine:
            errors = np.asarray(r["final_task_errors"])
            assert len(errors) == 6
            assert bool(r["success"]) == (r["failure_kind"] is None)
            assert bool(errors.max() <= 0.02) == bool(r["success"]) or r["failure_kind"] not in (None, "not reached")
            assert bool(r["strict_success"]) == bool(r["success"] and errors.max() <= 1e-3)
    assert reached_somewhere and failed_somewhere  # not vacuous: both kinds of rows are counted
