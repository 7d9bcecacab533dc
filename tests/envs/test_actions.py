import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_index.envs.actions import ActionMapper
from lerobot_index.intent import get_hand_model

OUTPUT_MAX = np.array([0.05, 0.05, 0.05, 0.5, 0.5, 0.5])


@pytest.fixture(params=["fdh6", "inspire"])
def mapper(request):
    return ActionMapper(get_hand_model(request.param), OUTPUT_MAX)


def _in_range_actions(mapper, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = mapper.hand.joint_limits.T
    arm = rng.uniform(-0.02, 0.02, (n, 3)), rng.uniform(-0.2, 0.2, (n, 3))
    return np.concatenate([*arm, rng.uniform(lo, hi, (n, 6))], axis=1)


def test_physical_to_robosuite_to_physical_round_trip_is_exact(mapper):
    frames = Rotation.random(20, random_state=1).as_matrix()
    for action, frame in zip(_in_range_actions(mapper, 20), frames, strict=True):
        mapped = mapper.to_robosuite(action, frame)
        assert mapped.clipped == 0
        back = mapper.from_robosuite(mapped.arm, mapped.hand, frame)
        np.testing.assert_allclose(back, action, atol=1e-6)


def test_translation_is_rotated_into_the_osc_frame_and_scaled_by_output_max(mapper):
    frame = Rotation.from_euler("x", 25, degrees=True).as_matrix()  # OSC's tilted right_center frame
    action = np.zeros(12)
    action[:3] = [0.0, 0.01, 0.0]
    action[6:] = mapper.hand.joint_limits[:, 0]
    mapped = mapper.to_robosuite(action, frame)
    np.testing.assert_allclose(mapped.arm[:3], frame @ [0, 0.01, 0] / 0.05)
    np.testing.assert_allclose(mapped.hand, -1.0)


def test_out_of_range_components_are_clipped_and_counted(mapper):
    action = _in_range_actions(mapper, 1)[0]
    action[0] = 0.2  # 4x the per-step translation limit
    action[6] = mapper.hand.joint_limits[0, 1] + 0.5
    mapped = mapper.to_robosuite(action, np.eye(3))
    assert mapped.clipped == 2
    assert mapped.arm[0] == 1.0 and mapped.hand[0] == 1.0


@pytest.mark.parametrize("shape", [(11,), (13,), (2, 12), ()])
def test_wrong_action_shape_is_rejected(mapper, shape):
    with pytest.raises(ValueError, match=r"shape \(12,\)"):
        mapper.to_robosuite(np.zeros(shape), np.eye(3))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_are_rejected_naming_the_dims(mapper, bad):
    action = np.zeros(12)
    action[4] = bad
    with pytest.raises(ValueError, match=r"NaN/Inf at dims \[4\]"):
        mapper.to_robosuite(action, np.eye(3))


def test_a_non_delta_arm_controller_is_refused():
    config = {"body_parts": {"right": {"type": "OSC_POSE", "input_type": "absolute"}}}
    with pytest.raises(ValueError, match="delta"):
        ActionMapper.from_controller_config(get_hand_model("fdh6"), config)
