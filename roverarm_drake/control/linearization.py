"""The closed loop's Jacobian ``A = d qdot / d q`` at a context, from the AutoDiffXd diagram.

Drake's ``Linearize`` and ``FirstOrderTaylorApproximation`` take a system whose state is
either all continuous or all discrete. The kinematic closed loop has both: ``q`` (continuous)
and the controller's memory (last steering angle, driving direction, phase) and the source's
motion flag (discrete). :func:`closed_loop_jacobian` linearizes the continuous part at one
instant with the discrete state held at its values in ``context``, as the integrator sees it
between two steps: it converts the diagram with ``ToAutoDiffXd()``, copies time, state and
parameters, seeds ``q`` and reads the gradient of ``EvalTimeDerivatives``.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.framework import Context, Diagram


def closed_loop_jacobian(diagram: Diagram, context: Context) -> tuple[np.ndarray, np.ndarray]:
    """``(qdot, A)`` of the closed loop at ``context``: the time derivatives of the continuous
    state and their Jacobian ``A = d qdot / d q``, the discrete state held fixed.

    Args:
        diagram: a float diagram whose systems convert to ``AutoDiffXd`` (the kinematic diagram
            with the ``dls`` solver, no limits and no singularity-robust damping).
        context: a context of ``diagram`` (for example a simulator's, at some time on the motion).
    """
    converted = diagram.ToAutoDiffXd()
    converted_context = converted.CreateDefaultContext()
    converted_context.SetTimeStateAndParametersFrom(context)
    state = context.get_continuous_state_vector().CopyToVector()
    converted_context.SetContinuousState(InitializeAutoDiff(state).flatten())
    derivatives = converted.EvalTimeDerivatives(converted_context).CopyToVector()
    return ExtractValue(derivatives).ravel(), ExtractGradient(derivatives)
