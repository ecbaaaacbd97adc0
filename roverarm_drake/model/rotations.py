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
the values; the small-angle branches are the series, whose derivatives are finite at zero). On float arrays
:func:`rotation_vector` and :func:`orientation_error` take a fast path written on Python floats (the
controller calls them at every evaluation); their plain forms, :func:`rotation_vector_any_scalar` and
:func:`orientation_error_any_scalar`, run on any scalar, and ``tests/test_pose_task.py`` holds the two equal to
round-off. :func:`rotation_matrix` of a float array (the pose motion's slerp) is its plain form's operations
without their set-up, held equal to :func:`rotation_matrix_any_scalar` bit for bit.
"""

from __future__ import annotations

import math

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
    """``exp([r]_x)`` (Rodrigues): the rotation matrix of a rotation vector (rad); float arrays take the fast path
    (:func:`_rotation_matrix_of_floats`)."""
    r = np.asarray(rotation_vector)
    if r.dtype == np.float64:
        return _rotation_matrix_of_floats(r)
    return rotation_matrix_any_scalar(r)


#: The identity, read-only: the first term of Rodrigues' formula.
_IDENTITY = np.eye(3)
_IDENTITY.setflags(write=False)


def _rotation_matrix_of_floats(r: np.ndarray) -> np.ndarray:
    """:func:`rotation_matrix_any_scalar` of a float array: the same products (``np.dot``, numpy's BLAS calls of
    ``@``) and the same scalar operations on Python floats, without the generic set-up."""
    angle_squared = float(np.dot(r, r))
    x, y, z = r.tolist()
    zero = 0.0 * x
    k = np.array([[zero, -z, y], [z, zero, -x], [-y, x, zero]])
    if angle_squared < SMALL_ANGLE**2:
        return _IDENTITY + (1.0 - angle_squared / 6.0) * k + (0.5 - angle_squared / 24.0) * np.dot(k, k)
    angle = math.sqrt(angle_squared)
    sine, cosine = float(np.sin(angle)), float(np.cos(angle))  # numpy's, as the plain form's
    return _IDENTITY + (sine / angle) * k + ((1.0 - cosine) / angle_squared) * np.dot(k, k)


def rotation_matrix_any_scalar(rotation_vector: np.ndarray) -> np.ndarray:
    """:func:`rotation_matrix` on any scalar (the plain form)."""
    r = np.asarray(rotation_vector)
    angle_squared = r @ r
    k = skew(r)
    if _value(angle_squared) < SMALL_ANGLE**2:
        # sin(t)/t = 1 - t^2/6, (1 - cos t)/t^2 = 1/2 - t^2/24.
        return np.eye(3) + (1.0 - angle_squared / 6.0) * k + (0.5 - angle_squared / 24.0) * (k @ k)
    angle = np.sqrt(angle_squared)
    return np.eye(3) + (np.sin(angle) / angle) * k + ((1.0 - np.cos(angle)) / angle_squared) * (k @ k)


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """``log(R)``: the rotation vector (rad, angle in [0, pi]) of a rotation matrix; float arrays take the fast
    path on Python floats."""
    m = np.asarray(rotation)
    if m.dtype == np.float64:
        vector = _log_of_floats(m.tolist())
        if vector is not None:
            return np.array(vector)
    return rotation_vector_any_scalar(m)


def rotation_vector_of_rows(rows: list[list[float]]) -> list[float]:
    """:func:`rotation_vector` of a rotation matrix of floats given as its rows (``matrix.tolist()``), as a list: the
    same values without the array conversions."""
    vector = _log_of_floats(rows)
    return vector if vector is not None else rotation_vector_any_scalar(np.array(rows)).tolist()


def rotation_vector_any_scalar(rotation: np.ndarray) -> np.ndarray:
    """:func:`rotation_vector` on any scalar (the plain form)."""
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
    """``log(R_d R^T)`` in the world frame (rad), of two orientations given as rotation vectors; float arrays
    take the fast path on Python floats."""
    desired, actual = np.asarray(desired), np.asarray(actual)
    if desired.dtype == np.float64 and actual.dtype == np.float64:
        d, a = _exp_of_floats(desired.tolist()), _exp_of_floats(actual.tolist())
        # R_d R^T, row i column j: d_i . a_j, summed left to right (written out: no comprehension frames).
        (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = d
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
        product = [
            [d00 * a00 + d01 * a01 + d02 * a02, d00 * a10 + d01 * a11 + d02 * a12, d00 * a20 + d01 * a21 + d02 * a22],
            [d10 * a00 + d11 * a01 + d12 * a02, d10 * a10 + d11 * a11 + d12 * a12, d10 * a20 + d11 * a21 + d12 * a22],
            [d20 * a00 + d21 * a01 + d22 * a02, d20 * a10 + d21 * a11 + d22 * a12, d20 * a20 + d21 * a21 + d22 * a22],
        ]
        vector = _log_of_floats(product)
        return np.array(vector) if vector is not None else rotation_vector_any_scalar(np.array(product))
    return orientation_error_any_scalar(desired, actual)


def orientation_error_any_scalar(desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """:func:`orientation_error` on any scalar (the plain form)."""
    return rotation_vector_any_scalar(rotation_matrix(desired) @ rotation_matrix(actual).T)


def _exp_of_floats(vector: list[float]) -> list[list[float]]:
    """:func:`rotation_matrix` of a rotation vector of floats, as rows: ``I + a K + b K^2``, ``K^2 = r r^T - t^2 I``."""
    x, y, z = vector
    angle_squared = x * x + y * y + z * z
    if angle_squared < SMALL_ANGLE**2:
        a, b = 1.0 - angle_squared / 6.0, 0.5 - angle_squared / 24.0
    else:
        angle = math.sqrt(angle_squared)
        a, b = math.sin(angle) / angle, (1.0 - math.cos(angle)) / angle_squared
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    return [
        [1.0 + b * (x * x - angle_squared), bxy - a * z, bxz + a * y],
        [bxy + a * z, 1.0 + b * (y * y - angle_squared), byz - a * x],
        [bxz - a * y, byz + a * x, 1.0 + b * (z * z - angle_squared)],
    ]


def _log_of_floats(m: list[list[float]]) -> list[float] | None:
    """:func:`rotation_vector` of a rotation matrix of floats (rows), or None near a half turn (the plain form's
    branch there)."""
    vx, vy, vz = 0.5 * (m[2][1] - m[1][2]), 0.5 * (m[0][2] - m[2][0]), 0.5 * (m[1][0] - m[0][1])
    cosine = 0.5 * (m[0][0] + m[1][1] + m[2][2] - 1.0)
    sine_squared = vx * vx + vy * vy + vz * vz
    if sine_squared < SMALL_ANGLE**2:
        if cosine > 0:
            factor = 1.0 + sine_squared / 6.0
            return [vx * factor, vy * factor, vz * factor]
        return None
    sine = math.sqrt(sine_squared)
    factor = math.atan2(sine, cosine) / sine
    return [vx * factor, vy * factor, vz * factor]


#: The reference direction of :func:`swing_entries`: the world's down, -z.
SWING_REFERENCE = (0.0, 0.0, -1.0)


def _swing_factors(direction: np.ndarray) -> tuple:
    """``f = theta / sin(theta)`` and ``df/dc`` of a unit direction ``a``, with ``c = cos(theta) = -a_z`` and
    ``sin(theta) = |(a_x, a_y)|``: ``theta`` is the angle between ``a`` and the world's down. Near ``theta = 0``
    the series ``1 + theta^2 / 6`` and ``-1/3``; undefined at ``theta = pi`` (``a`` straight up)."""
    x, y, z = direction
    sine_squared = x * x + y * y
    if _value(sine_squared) < SMALL_ANGLE**2 and _value(z) < 0:
        return 1.0 + sine_squared / 6.0, -1.0 / 3.0 + 0.0 * z
    sine, cosine = np.sqrt(sine_squared), -z
    angle = np.arctan2(sine, cosine)
    return angle / sine, -(sine - angle * cosine) / (sine * sine_squared)


def swing_entries(direction: np.ndarray) -> np.ndarray:
    """The two entries ``(s_x, s_y)`` (rad) of a unit world direction ``a``: the world x and y components of
    the rotation vector ``s`` of the shortest rotation that turns the world's down (``-z``) into ``a``
    (``s = theta (-z x a) / |(-z x a)|``, perpendicular to z, ``|s| = theta`` the angle from straight down).
    ``(0, 0)`` is straight down, ``(0, -pi/2)`` along world +x, ``(pi/2, 0)`` along +y. Regular for every ``a``
    but straight up (``theta = pi``). Any scalar."""
    x, y, _ = direction
    factor, _ = _swing_factors(direction)
    return np.array([factor * y, -factor * x])


def swing_direction(entries: np.ndarray) -> np.ndarray:
    """The unit world direction of :func:`swing_entries` ``(s_x, s_y)`` (its inverse), any scalar."""
    s_x, s_y = entries
    angle_squared = s_x * s_x + s_y * s_y
    if _value(angle_squared) < SMALL_ANGLE**2:
        sine_over_angle, cosine = 1.0 - angle_squared / 6.0, 1.0 - angle_squared / 2.0
    else:
        angle = np.sqrt(angle_squared)
        sine_over_angle, cosine = np.sin(angle) / angle, np.cos(angle)
    return np.array([-sine_over_angle * s_y, sine_over_angle * s_x, -cosine])


def swing_rate_rows(direction: np.ndarray) -> np.ndarray:
    """``d(s_x, s_y)/d omega`` (2 x 3): the rates of :func:`swing_entries` of a direction ``a`` turned by the
    angular velocity ``omega`` (world), ``da/dt = omega x a``; the component of ``omega`` along ``a`` does
    not move it, so the rows are perpendicular to ``a``. Any scalar."""
    x, y, _ = direction
    factor, slope = _swing_factors(direction)
    # d(s_x, s_y)/da, with c = -a_z: [[0, f, -f' a_y], [-f, 0, f' a_x]].
    zero = 0.0 * x
    entries_by_direction = np.array([[zero, factor, -slope * y], [-factor, zero, slope * x]])
    return entries_by_direction @ -skew(direction)
