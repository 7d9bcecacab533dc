"""The scripted NutAssemblyRound expert's demo, replayed the way robosuite's player replays it."""

import numpy as np
import pytest

from lerobot_index.experts.episodes import make_expert_env
from lerobot_index.experts.nut_assembly import NutAssemblyExpert, NutParams
from tests.experts.demo_replay import collect_and_replay

SUCCEEDING_SEED = 4
"""A seed whose scripted episode puts the nut on the peg (measured: 38 of seeds 0-49 do, among them 0, 1, 2, 4
and 5, as benchmarks/results/experts.json records)."""


@pytest.fixture(scope="module")
def nut_replay(tmp_path_factory):
    return collect_and_replay("NutAssemblyRound", "fdh6", SUCCEEDING_SEED, tmp_path_factory.mktemp("demos"))


@pytest.mark.slow
def test_a_scripted_nut_assembly_demo_replays_every_recorded_configuration_exactly(nut_replay):
    summary, seed, errors = nut_replay.summary, nut_replay.seed, nut_replay.errors
    assert summary["demos"] == 1 and seed == SUCCEEDING_SEED  # the first seed tried succeeded
    assert errors.max() == 0.0  # bit-exact on the recording machine


@pytest.mark.slow
def test_a_scripted_nut_assembly_episode_replays_to_the_recorded_success(nut_replay):
    # it did not before the replay set OSC's nullspace posture to the recording's
    success = nut_replay.success
    assert success


@pytest.fixture(scope="module")
def pinches_over_nut_yaws():
    """Per placement (ten seeds; robosuite's sampler turns the nut to any yaw) the expert's grasp plan: the
    pinch point's angle about the nut's axis away from the handle, the wrist turn, the pinch's radius."""
    env = make_expert_env("NutAssemblyRound")
    plans = []
    for seed in range(10):
        env.reset(seed=seed)
        expert = NutAssemblyExpert(env.sim, NutParams())
        pinch, handle = expert.object_base() - expert.nut_centre(), expert.handle_dir()
        between = np.arctan2(pinch[1], pinch[0]) - np.arctan2(handle[1], handle[0])
        between = abs((between + np.pi) % (2 * np.pi) - np.pi)
        plans.append((np.degrees(between), np.degrees(expert.grasp_yaw), np.linalg.norm(pinch[:2])))
    env.close()
    return np.array(plans)


def test_the_ring_pinch_keeps_the_fingers_off_the_handle_at_every_nut_yaw(pinches_over_nut_yaws):
    assert pinches_over_nut_yaws[:, 0].min() >= 45.0


def test_the_ring_pinch_turns_the_wrist_only_within_its_reachable_range(pinches_over_nut_yaws):
    turns = pinches_over_nut_yaws[:, 1]
    assert turns.min() >= -35.0 - 1e-6 and turns.max() <= 70.0 + 1e-6


def test_the_pinch_point_lies_on_the_rings_wall(pinches_over_nut_yaws):
    radii = pinches_over_nut_yaws[:, 2]
    assert radii.min() > 0.031 and radii.max() < 0.054  # between the hole (3.1 cm) and the outside (5.4 cm)


def test_the_hold_commands_each_hand_joint_the_squeeze_past_where_it_stopped():
    env = make_expert_env("NutAssemblyRound")
    try:
        env.reset(seed=0)
        expert = NutAssemblyExpert(env.sim, NutParams())
        stopped = env.sim.hand_qpos()
        hand = env.sim.hand
        low, high = hand.normalized_to_joints(-np.ones(6)), hand.normalized_to_joints(np.ones(6))
        commanded = hand.normalized_to_joints(expert.hold_where_stopped(0.2))
    finally:
        env.close()
    np.testing.assert_allclose(commanded, np.clip(stopped + 0.2, low, high), atol=1e-9)


def test_the_lift_is_quick_and_a_regrasp_approaches_at_the_approach_speed():
    env = make_expert_env("NutAssemblyRound")
    env.reset(seed=0)
    params = NutParams()
    expert = NutAssemblyExpert(env.sim, params)
    expert.goto("lift")
    assert expert.servo.max_step == expert.lift_step > params.max_step
    expert.regrasp()  # the nut slipped in the lift
    assert expert.phase == "pre" and expert.servo.max_step == params.max_step
    env.close()
