"""The soft tasks of a tip-only reaching scenario: what the controller does with the redundancy.

A user who asks the robot to reach a point names only the tip's target. The
configuration controller then has more coordinates than rows (``n + 3`` against
the no-slip row and the tip's two), and resolves the rest with weighted soft
tasks (configuration control's ``W_c`` and ``W_v``):

- :class:`~roverarm_drake.model.tasks.HeadingToward` the tip target, target 0
  (rad), weight :attr:`TipOnlyWeights.heading`: the rover turns toward where
  the tip must go, so it drives there instead of asking the arm for what only
  the base can give (a car-like rover cannot move sideways);
- optionally (:attr:`TipOnlyWeights.manipulability` > 0; 0 by default)
  :class:`~roverarm_drake.model.tasks.Manipulability` of the arm, target its
  largest value (m^2, two links or more), weight
  :attr:`TipOnlyWeights.manipulability` over that largest value squared (so
  the weight is that of the relative error): the arm kept away from its
  stretched and folded postures. It is off by default: on the first 30 tasks
  of ``sims/sweeps/reaching_planar.yaml`` the heading alone reaches each of
  them within 1 mm as it does with it, and its analytic gradient doubles the
  cost of a solve;
- ``W_v``: every rate weighted :attr:`TipOnlyWeights.rates` (damping: the
  least-norm rates in the directions no task asks for, and a finite solve at
  every configuration).

The tip and the no-slip row keep weight 1, the soft tasks far less, so the tip
is what the solve meets first. The tasks agree at the end (the rover facing the
target from where the arm reaches it, at its largest manipulability when that
task is on), so a reached tip is not pulled off by them.
"""

from __future__ import annotations

from dataclasses import dataclass

from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.tasks import ExtraTask, HeadingToward, Manipulability, maximum_manipulability


@dataclass(frozen=True)
class TipOnlyWeights:
    """The weights of the soft tasks against the tip's 1 (see the module's docstring).

    Attributes:
        heading: ``W_c`` of the heading toward the target (per rad^2 against per m^2).
        manipulability: ``W_c`` of the manipulability, of its error relative to the largest value.
        rates: ``W_v``, every rover and arm rate.
        heading_gain: ``K`` of the heading row (1/s).
        manipulability_gain: ``K`` of the manipulability row (1/s).
    """

    heading: float = 1.0e-2
    manipulability: float = 0.0
    rates: float = 1.0e-4
    heading_gain: float = 1.0
    manipulability_gain: float = 1.0


#: The defaults of a tip-only scenario (the ``tip_only`` reaching generator writes them).
TIP_ONLY_WEIGHTS = TipOnlyWeights()


@dataclass(frozen=True)
class SoftTasks:
    """The extra tasks of a tip-only scenario with their targets, weights (``W_c``) and gains (``K``)."""

    tasks: tuple[ExtraTask, ...]
    targets: tuple[float, ...]
    weights: tuple[float, ...]
    gains: tuple[float, ...]


def tip_only_soft_tasks(
    robot: RoverArm, tip_target: tuple[float, float], weights: TipOnlyWeights = TIP_ONLY_WEIGHTS
) -> SoftTasks:
    """The default soft tasks of ``robot`` reaching ``tip_target`` ``[x, y]`` (m).

    Heading toward the target for every arm; the arm's manipulability toward its largest value for
    two links or more (one link has none: ``det(J_a J_a^T)`` is 0 everywhere), unless its weight is 0.
    """
    tasks: list[ExtraTask] = [HeadingToward(target=[float(tip_target[0]), float(tip_target[1])])]
    targets, task_weights, gains = [0.0], [weights.heading], [weights.heading_gain]
    if robot.num_links >= 2 and weights.manipulability > 0:
        largest = maximum_manipulability(robot)
        tasks.append(Manipulability())
        targets.append(largest)
        task_weights.append(weights.manipulability / largest**2)
        gains.append(weights.manipulability_gain)
    return SoftTasks(tuple(tasks), tuple(targets), tuple(task_weights), tuple(gains))
