"""Random reaching tasks: the names of :mod:`roverarm_drake.apps.study.reaching`, where the generator lives."""

from roverarm_drake.apps.study.reaching import (
    ANGLE_RANGE,
    ELBOW_OFFSET_RANGE,
    END_EFFECTOR_OFFSET_RANGE,
    HEADING_OFFSET_RANGE,
    LINK_LENGTH_RANGE,
    MAX_LINKS,
    POSITION_RANGE,
    ROVER_LENGTH_RANGE,
    ReachingTask,
    random_reaching_scenarios,
    random_reaching_task,
    reaching_scenario_yaml,
    reaching_task_at,
)

__all__ = [
    "ANGLE_RANGE",
    "ELBOW_OFFSET_RANGE",
    "END_EFFECTOR_OFFSET_RANGE",
    "HEADING_OFFSET_RANGE",
    "LINK_LENGTH_RANGE",
    "MAX_LINKS",
    "POSITION_RANGE",
    "ROVER_LENGTH_RANGE",
    "ReachingTask",
    "random_reaching_scenarios",
    "random_reaching_task",
    "reaching_scenario_yaml",
    "reaching_task_at",
]
