"""The physical rover's drive-specific defaults come from the drive: every shipped scenario builds its
multibody rover, or is refused in one line that names what it lacks."""

from __future__ import annotations

import pytest

from roverarm_drake.multibody.bases import base_of, has_multibody_rover
from roverarm_drake.multibody.plant import make_multibody_plant, rover_config
from roverarm_drake.multibody.sdf import RoverDimensions
from roverarm_drake.scenario.schema import ScenarioError, load_scenario

from .conftest import shipped_scenarios
from .test_bad_input import assert_refused, run_main


@pytest.mark.parametrize("name", shipped_scenarios())
def test_every_shipped_scenario_has_a_multibody_rover_or_a_one_line_refusal(name, capsys):
    scenario = load_scenario(name)
    if not has_multibody_rover(scenario.drive):
        code, _, err = run_main(["model", name], capsys)
        assert_refused(code, err, "robot.drive")
        return
    if scenario.multibody.own_base is not None:  # the model's own base (checked against robot.drive when built)
        rover = make_multibody_plant(scenario)
        assert rover.mounted_arm is not None and rover.diagram.HasOutputPort("wheel_speeds")
        return
    if scenario.model_arm is not None:  # an arm of a model file: carried, or refused in one line naming it
        try:
            rover = make_multibody_plant(scenario)
        except ScenarioError as error:
            assert str(error).startswith("robot.arm") and "\n" not in str(error)
            return
        config = base_of(scenario.geometry, rover_config(scenario)).config
        assert rover.mounted_arm is not None
        # Its base frame sits on or above the chassis top.
        assert config.arm_height >= RoverDimensions.of(scenario.geometry, config).chassis_top - 1e-12
        return
    rover = make_multibody_plant(scenario)
    config = base_of(scenario.geometry, scenario.multibody).config
    assert rover.plant.num_positions() > 0
    # The arm's plane clears the wheel tops whatever the drive's wheels are.
    assert config.arm_height > 2 * config.wheel_radius


def test_the_differential_drives_arm_height_follows_its_wheels():
    scenario = load_scenario("diff_drive")  # 5 cm wheels: tops at 10 cm, above the car's 9 cm arm plane
    config = base_of(scenario.geometry, scenario.multibody).config
    assert config.arm_height == pytest.approx(2 * scenario.drive.wheel_radius + 0.02, abs=1e-15)
    car = base_of(load_scenario("paper").geometry, load_scenario("paper").multibody).config
    assert car.arm_height == 0.09
