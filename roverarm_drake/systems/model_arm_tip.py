"""ModelArmTip: the end-effector task's value of an arm of a model file, from a MultibodyPlant's body poses."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from roverarm_drake.model.arm import TipTask


class ModelArmTip(LeafSystem):
    """The tip task's value (``[p_WE rows, log(R_WT)]``, or the swing of an approach axis) of the physical rover's arm,
    from the tip body's pose.

    The tool point E and the tip frame T are fixed in one body L of the plant: ``X_LT`` and ``p_TE``. Its
    world pose comes from the plant's body poses, so the chassis's roll and pitch count; the entries are
    :meth:`~roverarm_drake.model.arm.TipTask.value`'s, as the model arm's own (the kinematic plant's
    ``end_effector_position``). Evaluated only when read (the loggers, at the log period).

    Input ports:
        body_poses: the plant's body poses in the world (abstract, list of RigidTransform).

    Output ports:
        end_effector_position: the tip task's entries (m, then rad for a pose's rotation vector), size
            ``tip_task.dimension``.
    """

    def __init__(self, tip_task: TipTask, body_index: int, X_LT: RigidTransform, p_TE: np.ndarray) -> None:
        super().__init__()
        self._tip_task = tip_task
        self._body = int(body_index)
        self._X_LT = RigidTransform(X_LT)
        self._p_TE = np.asarray(p_TE, float).copy()
        self._poses_port = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform]]([]))
        self.DeclareVectorOutputPort(
            "end_effector_position",
            tip_task.dimension,
            self._calc_tip,
            prerequisites_of_calc={self._poses_port.ticket()},
        )

    def _calc_tip(self, context: Context, output: BasicVector) -> None:
        X_WT = self._poses_port.Eval(context)[self._body] @ self._X_LT
        output.SetFromVector(self._tip_task.value(X_WT @ self._p_TE, X_WT.rotation().matrix()))
