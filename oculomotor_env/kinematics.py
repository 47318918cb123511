"""Rotation conventions of the eye, in one place.

Frame (head-fixed, MuJoCo): origin at the globe centre, **x anterior** (the primary line of
sight), **y the subject's left** (medial/nasal for the right eye), **z up**. Quaternions are
MuJoCo's ``(w, x, y, z)`` and rotate eye-fixed vectors into the head frame.

User-facing angles are anatomical, in degrees, for the right eye:

* horizontal > 0 = **abduction** (temporal, the subject's right; a rotation about -z),
* vertical > 0 = **elevation** (up; a rotation about -y),
* torsion > 0 = **extorsion** (top of the cornea toward temporal; a rotation about +x).

Fick angles: horizontal about the head's vertical axis first, then vertical about the rotated
horizontal axis, then torsion about the line of sight: ``R = Rz(-H) Ry(-V) Rx(T)``.
Helmholtz angles: vertical about the head's interaural axis first: ``R = Ry(-V) Rz(-H) Rx(T)``.
The rotation vector is ``angle * axis`` in the head frame (MuJoCo axes, degrees).

Listing's law: every orientation is reached from primary position by a rotation whose axis
lies in Listing's plane (the y-z plane, orthogonal to the primary line of sight). Any
orientation factors uniquely as ``q = q_L * q_T`` with ``q_L`` a Listing rotation and ``q_T``
a rotation by ``t`` about the eye-fixed line of sight; ``t = 2 atan2(q_x, q_w)`` is the
**torsion relative to Listing's plane** (deg, extorsion > 0). It is zero exactly for Listing
orientations, and ``q_L`` alone sets the gaze direction.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "quat_normalize",
    "quat_multiply",
    "quat_to_matrix",
    "quat_to_rotvec",
    "rotvec_to_quat",
    "axis_angle_quat",
    "gaze_direction",
    "fick_angles",
    "helmholtz_angles",
    "quat_from_fick",
    "quat_from_helmholtz",
    "listing_torsion",
    "listing_quat",
]

_R2D = 180.0 / math.pi
_D2R = math.pi / 180.0


def quat_normalize(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    n = math.sqrt(float(q @ q))
    if not math.isfinite(n) or n == 0:
        raise ValueError(f"quaternion {q} has no finite non-zero norm")
    q = q / n
    return q if q[0] >= 0 else -q


def quat_multiply(a, b) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def axis_angle_quat(axis, angle_deg: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    h = 0.5 * angle_deg * _D2R
    return np.concatenate([[math.cos(h)], math.sin(h) * axis])


def quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = quat_normalize(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_to_matrix_fast(q) -> np.ndarray:
    """:func:`quat_to_matrix` for a unit quaternion given as 4 floats (no normalisation; hot paths)."""
    w, x, y, z = q
    return np.array((
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    ))


def listing_quat_fast(horizontal_deg: float, vertical_deg: float) -> tuple:
    """:func:`listing_quat` in plain floats (w, x, y, z): the rotation from primary position about
    an axis in Listing's plane (x = 0) that brings the line of sight to these Fick angles."""
    h, v = horizontal_deg * _D2R, vertical_deg * _D2R
    cv = math.cos(v)
    g0, g1, g2 = cv * math.cos(h), -cv * math.sin(h), math.sin(v)
    s = math.sqrt(g1 * g1 + g2 * g2)
    if s < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    half = 0.5 * math.atan2(s, g0)
    k = math.sin(half) / s
    return (math.cos(half), 0.0, -g2 * k, g1 * k)


def quat_multiply_fast(a, b) -> tuple:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def quat_to_rotvec_fast(q) -> tuple:
    """:func:`quat_to_rotvec` (deg) for a unit quaternion of 4 floats."""
    w, x, y, z = q
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x * _R2D, 2.0 * y * _R2D, 2.0 * z * _R2D)
    k = 2.0 * math.atan2(s, w) / s * _R2D
    return (x * k, y * k, z * k)


def quat_to_rotvec(q) -> np.ndarray:
    """Rotation vector ``angle * axis`` in degrees (head frame, MuJoCo axes)."""
    q = quat_normalize(q)
    s = np.linalg.norm(q[1:])
    if s < 1e-12:
        return 2.0 * q[1:] * _R2D
    angle = 2.0 * math.atan2(s, q[0])
    return q[1:] / s * angle * _R2D


def rotvec_to_quat(rotvec_deg) -> np.ndarray:
    r = np.asarray(rotvec_deg, dtype=float) * _D2R
    angle = np.linalg.norm(r)
    if angle < 1e-12:
        return np.array([1.0, *(0.5 * r)]) / math.sqrt(1 + 0.25 * angle * angle)
    return np.concatenate([[math.cos(0.5 * angle)], math.sin(0.5 * angle) * r / angle])


def gaze_direction(q) -> np.ndarray:
    """Unit line of sight in the head frame (the eye-fixed x axis)."""
    return quat_to_matrix(q)[:, 0]


def fick_angles(q) -> np.ndarray:
    """(horizontal, vertical, torsion) Fick angles in degrees, anatomical signs."""
    return fick_from_matrix(quat_to_matrix(q))


def fick_from_matrix(R: np.ndarray) -> np.ndarray:
    """Fick angles (deg) of a rotation matrix (eye -> head frame)."""
    g = R[:, 0]
    horizontal = -math.atan2(g[1], g[0])
    vertical = math.asin(max(-1.0, min(1.0, g[2])))
    torsion = math.atan2(R[2, 1], R[2, 2])
    return np.array([horizontal, vertical, torsion]) * _R2D


def helmholtz_angles(q) -> np.ndarray:
    """(horizontal, vertical, torsion) Helmholtz angles in degrees, anatomical signs."""
    R = quat_to_matrix(q)
    g = R[:, 0]
    horizontal = -math.asin(max(-1.0, min(1.0, g[1])))
    vertical = math.atan2(g[2], g[0])
    torsion = math.atan2(-R[1, 2], R[1, 1])
    return np.array([horizontal, vertical, torsion]) * _R2D


def quat_from_fick(horizontal_deg: float, vertical_deg: float, torsion_deg: float = 0.0) -> np.ndarray:
    qz = axis_angle_quat([0, 0, 1], -horizontal_deg)
    qy = axis_angle_quat([0, 1, 0], -vertical_deg)
    qx = axis_angle_quat([1, 0, 0], torsion_deg)
    return quat_normalize(quat_multiply(quat_multiply(qz, qy), qx))


def quat_from_helmholtz(horizontal_deg: float, vertical_deg: float, torsion_deg: float = 0.0) -> np.ndarray:
    qy = axis_angle_quat([0, 1, 0], -vertical_deg)
    qz = axis_angle_quat([0, 0, 1], -horizontal_deg)
    qx = axis_angle_quat([1, 0, 0], torsion_deg)
    return quat_normalize(quat_multiply(quat_multiply(qy, qz), qx))


def listing_torsion(q) -> float:
    """Torsion relative to Listing's plane, degrees (extorsion > 0); see the module docstring."""
    q = quat_normalize(q)
    return 2.0 * math.atan2(q[1], q[0]) * _R2D


def listing_quat(horizontal_deg: float, vertical_deg: float) -> np.ndarray:
    """The Listing orientation (zero torsion) whose gaze has these Fick angles."""
    g = gaze_direction(quat_from_fick(horizontal_deg, vertical_deg, 0.0))
    axis = np.cross([1.0, 0.0, 0.0], g)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    angle = math.atan2(s, g[0])
    return np.concatenate([[math.cos(0.5 * angle)], math.sin(0.5 * angle) * axis / s])
