"""Rotations as rotation vectors, for any scalar: the orientation entries of a pose task and their error.

A rotation vector ``r = theta a`` (rad) is the rotation of angle ``theta`` in [0, pi] about the unit axis
``a``: ``R = exp([r]_x)`` (:func:`rotation_matrix`, Rodrigues' formula) and ``r = log(R)``
(:func:`rotation_vector`). The orientation error of a pose task is

    e_R = log(R_d R^T)

in the world frame: the rotation that takes the actual orientation ``R`` to the desired ``R_d``. Near
``e_R = 0`` its rate is ``omega_d - omega``, the desired minus the actual spatial angular velocity (world
frame), so the angular rows of a pose task's Jacobian are those of ``omega`` and the feedback
``K e_R`` makes ``de_R/dt = -K e_R`` to first order.

Every function runs on float arrays and on object arrays of ``AutoDiffXd`` (the branches are chosen on
the values; the small-angle branches are the series, whose derivatives are finite at zero).
"""

from __future__ import annotations

import numpy as np

#: Below this ``sin theta`` (and ``theta``) the series of the small-angle branch is exact to round-off.
SMALL_ANGLE = 1e-7


def _value(x) -> float:
    return float(x.value()) if hasattr(x, "value") else float(x)


def skew(vector: np.ndarray) -> np.ndarray:
    """``[v]_x``, the cross-product matrix of a 3-vector."""
    x, y, z = vector
    zero = 0.0 * x
    return np.array([[zero, -z, y], [z, zero, -x], [-y, x, zero]])


def rotation_matrix(rotation_vector: np.ndarray) -> np.ndarray:
    """``exp([r]_x)`` (Rodrigues): the rotation matrix of a rotation vector (rad)."""
    r = np.asarray(rotation_vector)
    angle_squared = r @ r
    k = skew(r)
    if _value(angle_squared) < SMALL_ANGLE**2:
        # sin(t)/t = 1 - t^2/6, (1 - cos t)/t^2 = 1/2 - t^2/24.
        return np.eye(3) + (1.0 - angle_squared / 6.0) * k + (0.5 - angle_squared / 24.0) * (k @ k)
    angle = np.sqrt(angle_squared)
    return np.eye(3) + (np.sin(angle) / angle) * k + ((1.0 - np.cos(angle)) / angle_squared) * (k @ k)


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """``log(R)``: the rotation vector (rad, angle in [0, pi]) of a rotation matrix."""
    m = np.asarray(rotation)
    # 2 sin(theta) a and 2 cos(theta) + 1.
    v = 0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    cosine = 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)
    sine_squared = v @ v
    if _value(sine_squared) < SMALL_ANGLE**2:
        if _value(cosine) > 0:  # near the identity: theta / sin(theta) = 1 + theta^2 / 6
            return v * (1.0 + sine_squared / 6.0)
        # Near a half turn: the axis from the symmetric part, (R + R^T) / 2 - cos I = (1 - cos) a a^T.
        symmetric = 0.5 * (m + m.T) - cosine * np.eye(3)
        k = int(np.argmax([_value(symmetric[i, i]) for i in range(3)]))
        axis = symmetric[:, k] / np.sqrt(symmetric[k, k] * (1.0 - cosine))
        if _value(axis @ v) < 0:
            axis = -axis
        return np.arctan2(np.sqrt(sine_squared), cosine) * axis
    sine = np.sqrt(sine_squared)
    return (np.arctan2(sine, cosine) / sine) * v


def orientation_error(desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """``log(R_d R^T)`` in the world frame (rad), of two orientations given as rotation vectors."""
    return rotation_vector(rotation_matrix(desired) @ rotation_matrix(actual).T)
