"""Rotation conventions: known rotations give the documented angles and torsion."""

import math

import numpy as np
import pytest

from oculomotor_env import kinematics as kin


def test_sign_conventions_in_head_frame():
    # 20 deg abduction of the right eye = gaze toward the subject's right = -y
    g = kin.gaze_direction(kin.axis_angle_quat([0, 0, -1], 20))
    assert g[1] < 0 and g[0] > 0
    assert kin.fick_angles(kin.axis_angle_quat([0, 0, -1], 20)) == pytest.approx([20, 0, 0], abs=1e-9)
    # elevation = rotation about -y: gaze goes up
    q_up = kin.axis_angle_quat([0, -1, 0], 15)
    assert kin.gaze_direction(q_up)[2] > 0
    assert kin.fick_angles(q_up) == pytest.approx([0, 15, 0], abs=1e-9)
    # +x rotation = extorsion: the top of the cornea (eye-fixed +z) moves temporally (-y)
    q_ex = kin.axis_angle_quat([1, 0, 0], 5)
    top = kin.quat_to_matrix(q_ex) @ [0, 0, 1]
    assert top[1] < 0
    assert kin.fick_angles(q_ex) == pytest.approx([0, 0, 5], abs=1e-9)
    assert kin.listing_torsion(q_ex) == pytest.approx(5.0)


def test_fick_helmholtz_round_trip_and_difference():
    rng = np.random.default_rng(0)
    for h, v, t in rng.uniform(-40, 40, size=(50, 3)):
        assert kin.fick_angles(kin.quat_from_fick(h, v, t)) == pytest.approx([h, v, t], abs=1e-9)
        assert kin.helmholtz_angles(kin.quat_from_helmholtz(h, v, t)) == pytest.approx([h, v, t], abs=1e-9)
    # Fick (30, 30) is not Helmholtz (30, 30): the vertical angle differs in oblique gaze
    q = kin.quat_from_fick(30, 30, 0)
    hh = kin.helmholtz_angles(q)
    expected_v = math.degrees(math.atan2(math.sin(math.radians(30)), math.cos(math.radians(30)) ** 2))
    assert hh[1] == pytest.approx(expected_v, abs=1e-9)  # tan(V_helm) = tan(V_fick)/cos(H_fick)
    assert hh[0] == pytest.approx(math.degrees(math.asin(math.sin(math.radians(30)) * math.cos(math.radians(30)))), abs=1e-9)


def test_listing_orientation_has_zero_listing_torsion_and_known_fick_false_torsion():
    for h, v in [(30, 30), (-20, 25), (15, -35)]:
        q = kin.listing_quat(h, v)
        assert abs(q[1]) < 1e-12  # rotation axis in Listing's plane
        assert kin.listing_torsion(q) == pytest.approx(0.0, abs=1e-9)
        f = kin.fick_angles(q)
        assert f[:2] == pytest.approx([h, v], abs=1e-9)
        # Fick torsion of a Listing position: tan(T/2) = tan(H/2) tan(V/2)
        expected = 2 * math.degrees(math.atan(math.tan(math.radians(h / 2)) * math.tan(math.radians(v / 2))))
        assert f[2] == pytest.approx(expected, abs=1e-9)
    assert kin.fick_angles(kin.listing_quat(30, 30))[2] == pytest.approx(8.21, abs=0.01)


def test_listing_torsion_of_added_torsion():
    q = kin.quat_multiply(kin.listing_quat(20, -10), kin.axis_angle_quat([1, 0, 0], -3))
    assert kin.listing_torsion(q) == pytest.approx(-3.0, abs=1e-9)
    # gaze is untouched by torsion about the line of sight
    assert kin.gaze_direction(q) == pytest.approx(kin.gaze_direction(kin.listing_quat(20, -10)))


def test_rotation_vector():
    rv = kin.quat_to_rotvec(kin.axis_angle_quat([0, 0, 1], 30))
    assert rv == pytest.approx([0, 0, 30])
    for r in np.random.default_rng(1).uniform(-50, 50, size=(20, 3)):
        assert kin.quat_to_rotvec(kin.rotvec_to_quat(r)) == pytest.approx(r, abs=1e-9)
    with pytest.raises(ValueError):
        kin.quat_normalize([0, 0, 0, 0])
