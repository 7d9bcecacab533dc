"""The Stack expert's carry turns the hand so the pitched cube in its pinch is set down flat."""

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_index.experts.pinch import level_rotation

NO_LIMIT = np.pi


def tilt_deg(rot: np.ndarray) -> float:
    """Angle between a cube's most nearly vertical axis and +z (a cube looks the same on every face)."""
    return float(np.degrees(np.arccos(min(1.0, np.abs(rot[2]).max()))))


def test_the_levelling_turn_sets_a_pitched_and_yawed_cube_flat():
    cube = Rotation.from_euler("zyx", [30.0, 25.0, -12.0], degrees=True).as_matrix()
    assert tilt_deg(cube) > 20.0
    assert tilt_deg(level_rotation(cube, NO_LIMIT) @ cube) < 1e-6


def test_the_levelling_turn_is_about_a_horizontal_axis_so_the_wrist_keeps_its_yaw():
    cube = Rotation.from_euler("zyx", [30.0, 25.0, -12.0], degrees=True).as_matrix()
    turn = Rotation.from_matrix(level_rotation(cube, NO_LIMIT)).as_rotvec()
    assert abs(turn[2]) < 1e-9


def test_a_cube_resting_on_another_face_needs_no_turn():
    cube = Rotation.from_euler("xz", [90.0, 17.0], degrees=True).as_matrix()
    np.testing.assert_allclose(level_rotation(cube, NO_LIMIT), np.eye(3), atol=1e-9)


def test_the_levelling_turn_stops_at_its_limit():
    cube = Rotation.from_euler("y", 40.0, degrees=True).as_matrix()
    turn = level_rotation(cube, np.radians(30.0))
    assert abs(np.degrees(np.linalg.norm(Rotation.from_matrix(turn).as_rotvec())) - 30.0) < 1e-6
    assert abs(tilt_deg(turn @ cube) - 10.0) < 1e-6
