"""`full_qpos` against robosuite itself: the hand's actuator targets and its settled joints in a GR-1 env."""

import numpy as np
import pytest

from lerobot_index.intent import get_hand_model

GRIPPERS = {"fdh6": "default", "inspire": [["InspireRightHand", "InspireLeftHand"]]}


@pytest.fixture(scope="module", params=sorted(GRIPPERS))
def sim(request):
    import robosuite as suite
    from robosuite import load_composite_controller_config

    env = suite.make(
        "Lift",
        robots="GR1FixedLowerBody",
        gripper_types=GRIPPERS[request.param],
        controller_configs=load_composite_controller_config(controller="BASIC", robot="GR1FixedLowerBody"),
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        control_freq=30,
        ignore_done=True,
    )
    env.reset()
    yield request.param, env
    env.close()


def _hand_layout(env, hand):
    model = env.sim.model
    gripper = env.robots[0].gripper["right"]
    act_ids = [model.actuator_name2id(a) for a in gripper.actuators]
    joints = [model.joint_id2name(model.actuator_trnid[a, 0]) for a in act_ids]
    order = [hand.mjcf_joint_names.index(j.removeprefix(gripper.naming_prefix)) for j in joints]
    qpos_adr = [model.jnt_qposadr[model.joint_name2id(j)] for j in joints]
    return act_ids, order, qpos_adr


def _step_hand(env, a6, steps):
    action = np.zeros(env.action_dim)
    action[18:24] = a6  # right hand (BASIC composite layout); left hand held open
    action[24:30] = -1.0
    for _ in range(steps):
        env.step(action)


@pytest.mark.slow
def test_full_qpos_equals_robosuite_actuator_targets(sim):
    name, env = sim
    hand = get_hand_model(name)
    act_ids, order, _ = _hand_layout(env, hand)
    for a6 in np.random.default_rng(0).uniform(-1, 1, (3, 6)):
        _step_hand(env, a6, 1)
        expected = hand.full_qpos(hand.normalized_to_joints(a6))[order]
        np.testing.assert_allclose(env.sim.data.ctrl[act_ids], expected, atol=1e-9)


@pytest.mark.slow
def test_settled_hand_joints_follow_full_qpos_within_actuator_sag(sim):
    """The position actuators are low-gain (kp 2-4): settled joints sag a little under gravity, no more."""
    name, env = sim
    hand = get_hand_model(name)
    _, order, qpos_adr = _hand_layout(env, hand)
    for a6 in np.random.default_rng(1).uniform(-1, 1, (2, 6)):
        _step_hand(env, a6, 120)
        err = np.abs(env.sim.data.qpos[qpos_adr] - hand.full_qpos(hand.normalized_to_joints(a6))[order])
        assert err.mean() < 0.05 and err.max() < 0.2
