"""The task-agnostic environment state (`environment_state="task"`): one layout, meaningful on every task."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_index.envs.configs import RobosuiteDexEnvConfig
from lerobot_index.envs.dex_sim import LIFT_GOAL_CLEARANCE, DexSim, SimConfig
from lerobot_index.envs.gym_env import RobosuiteDexEnv
from lerobot_index.envs.tasks import TASK_STATE_NAMES, TASK_STATE_PARTS, TASKS


def _named(sim: DexSim) -> dict[str, np.ndarray]:
    values = sim.task_state()
    return {
        part: values[[TASK_STATE_NAMES.index(f"{part}_{a}") for a in axes]] for part, axes in TASK_STATE_PARTS
    }


def _to_world(sim: DexSim, point_base: np.ndarray) -> np.ndarray:
    t_base, r_base = sim.base_pose()
    return r_base @ point_base + t_base


@pytest.fixture(scope="module")
def sims():
    sims = {name: DexSim(SimConfig(task=name)) for name in TASKS}
    for sim in sims.values():
        sim.reset(seed=5)
    yield sims
    for sim in sims.values():
        sim.close()


def test_every_task_gives_the_same_sixteen_values(sims):
    for name, sim in sims.items():
        assert sim.task_state().shape == (len(TASK_STATE_NAMES),) == (16,), name
        assert sim.task_state().dtype == np.float32


def test_the_object_pose_is_the_task_object_s_world_pose_in_the_base_frame(sims):
    for name, sim in sims.items():
        state = _named(sim)
        data = sim.env.sim.data
        np.testing.assert_allclose(
            _to_world(sim, state["object_pos"]), data.xpos[sim.object_body_id], atol=1e-5, err_msg=name
        )
        _, r_base = sim.base_pose()
        world = r_base @ Rotation.from_quat(state["object_quat"]).as_matrix()
        expected = Rotation.from_quat(data.xquat[sim.object_body_id], scalar_first=True).as_matrix()
        np.testing.assert_allclose(world, expected, atol=1e-5, err_msg=name)


def test_the_reach_vector_runs_from_the_palm_s_grip_site_to_the_object_s_reach_point(sims):
    for name, sim in sims.items():
        grip = sim.env.sim.data.get_site_xpos(sim.gripper.important_sites["grip_site"])
        _, r_base = sim.base_pose()
        np.testing.assert_allclose(
            r_base @ _named(sim)["reach"], sim.object_point() - grip, atol=1e-5, err_msg=name
        )


def test_the_reach_vector_does_not_move_when_the_fingers_do():
    sim = DexSim(SimConfig(task="Lift"))
    try:
        sim.reset(seed=1)
        before, grasp_before = _named(sim)["reach"], sim.grasp_point()
        sim.env.sim.data.qpos[sim.hand_qpos_adr] = sim.hand.joint_limits[:, 1]  # every finger closed
        sim.env.sim.forward()
        assert np.linalg.norm(sim.grasp_point() - grasp_before) > 0.01  # the funnel's grasp point moved
        np.testing.assert_allclose(_named(sim)["reach"], before, atol=1e-6)
    finally:
        sim.close()


def test_object_to_goal_is_goal_minus_object(sims):
    for name, sim in sims.items():
        state = _named(sim)
        np.testing.assert_allclose(
            state["object_to_goal"], state["goal_pos"] - state["object_pos"], atol=1e-6, err_msg=name
        )


def test_the_lift_goal_is_above_robosuite_s_success_height():
    # robosuite's Lift succeeds once the cube is 4 cm over the table: the goal asks for more
    sim = DexSim(SimConfig(task="Lift"))
    try:
        sim.reset(seed=2)
        env = sim.env
        goal_world = _to_world(sim, _named(sim)["goal_pos"])
        assert goal_world[2] == pytest.approx(env.model.mujoco_arena.table_offset[2] + LIFT_GOAL_CLEARANCE)
        assert goal_world[2] > env.model.mujoco_arena.table_offset[2] + 0.04
        cube = env.sim.data.body_xpos[env.cube_body_id]
        np.testing.assert_allclose(goal_world[:2], cube[:2], atol=1e-6)  # straight up
    finally:
        sim.close()


def test_the_stack_goal_rests_cube_a_on_cube_b_s_top_face(sims):
    sim = sims["Stack"]
    env = sim.env
    goal_world = _to_world(sim, _named(sim)["goal_pos"])
    cube_b = env.sim.data.body_xpos[env.cubeB_body_id]
    np.testing.assert_allclose(goal_world[:2], cube_b[:2], atol=1e-6)
    assert goal_world[2] - cube_b[2] == pytest.approx(env.cubeA.size[2] + env.cubeB.size[2], abs=1e-6)


def test_the_pick_place_goal_is_inside_the_can_s_bin(sims):
    sim = sims["PickPlaceCan"]
    env = sim.env
    goal_world = _to_world(sim, _named(sim)["goal_pos"])
    # robosuite's not_in_bin: inside the bin's x / y extent
    assert env.not_in_bin(goal_world, env.object_id) is False


def test_the_nut_goal_is_on_the_round_peg(sims):
    sim = sims["NutAssemblyRound"]
    env = sim.env
    goal_world = _to_world(sim, _named(sim)["goal_pos"])
    assert env.on_peg(goal_world, 1)  # robosuite: peg index 1 is the round nut's


def test_the_env_observes_the_task_state_in_the_task_layout():
    env = RobosuiteDexEnv(task="Stack", use_cameras=False, environment_state="task")
    try:
        obs, _ = env.reset(seed=3)
        assert env.observation_space["environment_state"].shape == (16,)
        np.testing.assert_array_equal(obs["environment_state"], env.sim.task_state())
    finally:
        env.close()


def test_the_env_config_declares_sixteen_values_for_every_task_in_the_task_layout():
    for name in TASKS:
        config = RobosuiteDexEnvConfig(task=name, environment_state="task")
        assert config.features["environment_state"].shape == (16,), name
        assert config.gym_kwargs["environment_state"] == "task"


def test_an_unknown_layout_is_refused_by_name():
    with pytest.raises(ValueError, match=r"'poses'.*object, task"):
        RobosuiteDexEnvConfig(task="Lift", environment_state="poses")
