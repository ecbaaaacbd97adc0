"""The base's reduced velocities: ``qdot = S(q) u`` for every motion the drive's constraint rows allow.

``u`` holds the drive's own velocities and the arm rates. For a base with one no-slip row
``a = [a_x, a_y, a_phi, 0..]`` (the car-like rover, the differential drive: ``[sin phi, -cos phi, c]``)
``u = [v, phidot, thetadot]``: ``v`` is P's speed along the rover's axis (the direction of P's
motion the row allows, ``(-a_y, a_x) / |(a_x, a_y)|``, which is ``(cos phi, sin phi)`` for those
drives) and ``phidot`` the yaw rate, which moves P sideways by ``-a_phi / |(a_x, a_y)|^2 (a_x, a_y)``
(``c phidot`` to the left: a turn about the axle's midpoint R). The columns of ``S`` are then the two
virtual joints of a differential base, a translation along the axis and a rotation about R.
A holonomic base (no constraint row) has ``S = I`` and ``u = qdot``. The rows of ``J S`` are the
Jacobian with respect to ``u``: the constraint rows of ``J`` vanish on it (``a . S = 0``), so any
``u`` gives a ``qdot`` that does not slip.
"""

from __future__ import annotations

import math

import numpy as np

from roverarm_drake.model.layout import Layout


def num_reduced_velocities(layout: Layout) -> int:
    """Size of ``u``: the configuration's size less the constraint rows."""
    return layout.num_configurations - layout.num_constraints


def reduced_velocity_basis(constraint_rows: np.ndarray, layout: Layout) -> np.ndarray:
    """``S(q)``, shape (n + 3, n + 3 - constraints), from the drive's constraint rows at ``q`` (floats).

    Columns: the base's reduced velocities (``[v, phidot]`` with one no-slip row, ``[xdot, ydot, phidot]``
    with none; the yaw rate is always the last base column), then one per arm joint.

    Raises:
        ValueError: more than one constraint row, or a row that is not a no-slip row of the base's pose
            (non-zero arm entries, or no entry on P's position).
    """
    size, count = layout.num_configurations, layout.num_constraints
    basis = np.zeros((size, size - count))
    num_base = layout.num_base - count
    basis[layout.arm, num_base:] = np.eye(layout.num_joints)
    if count == 0:
        basis[layout.base, :num_base] = np.eye(layout.num_base)
        return basis
    if count > 1:
        raise ValueError(f"the reduced velocities take at most one constraint row, the drive has {count}")
    row = np.asarray(constraint_rows, float).reshape(-1)
    a_x, a_y, a_phi = row[Layout.x], row[Layout.y], row[Layout.heading]
    norm_squared = a_x * a_x + a_y * a_y
    if np.any(row[layout.arm] != 0.0) or not norm_squared > 0.0:
        raise ValueError(f"not a no-slip row of the base's pose: {np.array2string(row, precision=4)}")
    norm = math.sqrt(norm_squared)
    basis[Layout.x, 0], basis[Layout.y, 0] = -a_y / norm, a_x / norm
    basis[Layout.x, 1], basis[Layout.y, 1] = -a_phi * a_x / norm_squared, -a_phi * a_y / norm_squared
    basis[Layout.heading, 1] = 1.0
    return basis
