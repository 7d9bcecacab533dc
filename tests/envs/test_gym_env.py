import numpy as np
import pytest

from lerobot_index.envs.gym_env import RobosuiteDexEnv
from lerobot_index.envs.tasks import TASKS


def _open_hand_action(env, dz=0.0):
    action = np.zeros(12, dtype=np.float32)
    action[2] = dz
    action[6:] = env.sim.hand.joint_limits[:, 0]
    return action


@pytest.fixture(scope="module")
def env():
    env = RobosuiteDexEnv(task="Lift", use_cameras=False, episode_length=12)
    yield env
    env.close()


def _rollout(env, seed, steps=8):
    obs, _ = env.reset(seed=seed)
    states = [obs["agent_pos"]]
    for t in range(steps):
        obs, *_ = env.step(_open_hand_action(env, dz=0.01 if t < 4 else -0.01))
        states.append(obs["agent_pos"])
    return np.stack(states)


def test_same_seed_and_actions_give_the_same_observations(env):
    np.testing.assert_array_equal(_rollout(env, 7), _rollout(env, 7))


def test_different_seeds_place_the_object_differently(env):
    env.reset(seed=1)
    a = env.sim.object_point()
    env.reset(seed=2)
    assert np.linalg.norm(a - env.sim.object_point()) > 1e-4


def test_torso_is_leaned_at_reset_and_held(env):
    env.reset(seed=0)
    np.testing.assert_allclose(env.sim.torso_qpos()[:2], [0.6, 0.85], atol=0.08)  # robosuite's init noise
    for _ in range(10):
        env.step(_open_hand_action(env))
    np.testing.assert_allclose(env.sim.torso_qpos()[:2], [0.6, 0.85], atol=0.01)


def test_environment_state_holds_the_cube_s_world_position_and_its_offset_from_the_right_grip_site(env):
    obs, _ = env.reset(seed=4)
    names = env.sim.object_state_names()
    values = dict(zip(names, obs["environment_state"], strict=True))
    data, robosuite_env = env.sim.env.sim.data, env.sim.env
    cube = data.get_body_xpos(robosuite_env.cube.root_body)
    np.testing.assert_allclose([values[f"cube_pos_{i}"] for i in range(3)], cube, atol=1e-6)
    grip = data.get_site_xpos(env.sim.gripper.important_sites["grip_site"])
    offset = [values[f"right_gripper_to_cube_pos_{i}"] for i in range(3)]
    np.testing.assert_allclose(offset, cube - grip, atol=1e-6)  # robosuite: cube minus grip site


def test_environment_state_is_robosuite_s_object_state_observation(env):
    obs, _ = env.reset(seed=6)
    forced = env.sim.env._get_observations(force_update=True)["object-state"]
    np.testing.assert_allclose(obs["environment_state"], forced, atol=1e-6)


@pytest.mark.parametrize("task", ["PickPlaceCan", "NutAssemblyRound", "Stack"])
def test_every_task_s_environment_state_is_robosuite_s_object_state_observation(task):
    """PickPlace and NutAssembly compute the object-to-gripper offsets from an inactive sensor and from the
    object pose that follows them: read in robosuite's order alone, they were all zero."""
    from lerobot_index.envs.dex_sim import DexSim, SimConfig

    sim = DexSim(SimConfig(task=task))
    try:
        sim.reset(seed=6)
        forced = sim.env._get_observations(force_update=True)["object-state"]
        values = dict(zip(sim.object_state_names(), sim.object_state(), strict=True))
        np.testing.assert_allclose(list(values.values()), forced, atol=1e-6)
        offsets = [v for name, v in values.items() if "_to_" in name and name.endswith(tuple("012"))]
        assert offsets and np.abs(offsets).max() > 0.01  # the offsets hold distances, not zeros
    finally:
        sim.close()


def test_reading_the_environment_state_leaves_robosuite_s_step_observations_unchanged():
    from lerobot_index.envs.dex_sim import DexSim, SimConfig

    sim = DexSim(SimConfig(task="Stack"))
    try:
        runs = []
        for read in (False, True):
            sim.reset(seed=3)
            observed = []
            for _ in range(4):
                if read:
                    sim.object_state()
                observed.append(sim.step(sim.hold_vector())["object-state"])
            runs.append(np.stack(observed))
        np.testing.assert_array_equal(runs[0], runs[1])
    finally:
        sim.close()


def test_right_hand_starts_clear_of_the_table(env):
    env.reset(seed=0)
    assert env.sim.fingertips_world()[:, 2].min() > 0.81  # table top at 0.80 m


def test_upward_delta_action_moves_the_eef_up_in_the_base_frame(env):
    obs, _ = env.reset(seed=0)
    p0 = obs["agent_pos"][:3].copy()
    for _ in range(6):
        obs, *_ = env.step(_open_hand_action(env, dz=0.01))
    moved = obs["agent_pos"][:3] - p0
    # robosuite's delta OSC re-targets from the achieved pose each step, so it realises ~15 % of each delta
    assert moved[2] > 0.005 and moved[2] > 3 * np.abs(moved[:2]).max()


def test_hand_history_is_edge_padded_at_reset_then_shifts_oldest_first(env):
    obs, _ = env.reset(seed=0)
    hist = obs["hand_history"].reshape(3, 6)
    np.testing.assert_array_equal(hist[0], hist[2])
    np.testing.assert_array_equal(hist[2], obs["agent_pos"][6:])
    prev = obs["agent_pos"][6:].copy()
    obs, *_ = env.step(_open_hand_action(env))
    hist = obs["hand_history"].reshape(3, 6)
    np.testing.assert_array_equal(hist[1], prev)
    np.testing.assert_array_equal(hist[2], obs["agent_pos"][6:])


def test_nan_action_raises_before_reaching_mujoco(env):
    env.reset(seed=0)
    qpos = env.sim.env.sim.data.qpos.copy()
    action = _open_hand_action(env)
    action[1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        env.step(action)
    np.testing.assert_array_equal(env.sim.env.sim.data.qpos, qpos)


def test_wrong_shape_action_raises(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(12,\)"):
        env.step(np.zeros(7))


def test_clipped_actions_are_counted_in_info(env):
    env.reset(seed=0)
    action = _open_hand_action(env, dz=0.5)
    _, _, _, _, info = env.step(action)
    assert info["action_clipped"] >= 1 and info["action_clipped_total"] == info["action_clipped"]


def test_episode_truncates_at_its_length_and_reports_its_funnel(env):
    env.reset(seed=0)
    for t in range(12):
        _, _, terminated, truncated, info = env.step(_open_hand_action(env))
        assert truncated == (t == 11) and not terminated
    assert set(info["episode_funnel"]) >= {"first_reach_step", "first_grasp_held_step", "first_success_step"}


def test_info_reports_reach_distance_contacts_and_eef_position(env):
    env.reset(seed=0)
    _, _, _, _, info = env.step(_open_hand_action(env))
    assert info["reach_distance"] > 0.03 and not info["reach"]
    assert info["contacts"] == 0 and not info["grasp"] and not info["is_success"]
    assert info["eef_pos"].shape == (3,)


@pytest.mark.slow
@pytest.mark.parametrize("hand", ["fdh6", "inspire"])
@pytest.mark.parametrize("task", sorted(TASKS))
def test_every_task_and_hand_resets_and_steps_with_rendering(task, hand):
    env = RobosuiteDexEnv(task=task, hand=hand, image_size=64, episode_length=3)
    try:
        obs, _ = env.reset(seed=0)
        assert obs["pixels"]["global"].shape == (64, 64, 3) and obs["pixels"]["wrist"].dtype == np.uint8
        assert obs["pixels"]["global"].std() > 5  # a rendered scene, not a blank frame
        for _ in range(3):
            obs, _, _, truncated, _ = env.step(_open_hand_action(env))
        assert truncated and np.isfinite(obs["agent_pos"]).all()
        assert obs["environment_state"].shape == env.observation_space["environment_state"].shape
        assert env.render().shape == (64, 64, 3)
        assert env.task_description == TASKS[task].instruction
    finally:
        env.close()


@pytest.mark.slow
def test_fast_render_draws_the_same_scene_without_multisampling():
    frames, samples = {}, {}
    for fast in (True, False):
        env = RobosuiteDexEnv(task="Lift", image_size=64, episode_length=3, fast_render=fast)
        try:
            obs, _ = env.reset(seed=3)
            env.reset(seed=3)  # a second reset keeps the settings
            frames[fast] = obs["pixels"]["global"].astype(np.float64)
            samples[fast] = env.sim.env.sim._render_context_offscreen.con.offSamples
        finally:
            env.close()
    assert samples == {True: 0, False: 4}
    # Same objects in the same places: the frames differ by shading (no shadows, aliased edges), not content.
    assert np.corrcoef(frames[True].ravel(), frames[False].ravel())[0, 1] > 0.95


def test_with_ready_hand_every_episode_starts_with_the_same_pre_shape_at_rest():
    env = RobosuiteDexEnv(task="Lift", use_cameras=False, episode_length=3, ready_hand=True)
    try:
        starts = []
        for seed in (0, 1):
            env.reset(seed=seed)
            data = env.sim.env.sim.data
            assert np.abs(data.qvel).max() == 0.0  # a rest state, as robosuite's playback restores it
            starts.append(env.sim.hand_qpos())
    finally:
        env.close()
    np.testing.assert_array_equal(starts[0], starts[1])
    lo, hi = env.sim.hand.joint_limits.T
    thumb_rotation = (starts[0][5] - lo[5]) / (hi[5] - lo[5])
    assert thumb_rotation > 0.9 and np.all(starts[0][:4] < 0.2)  # thumb opposed, fingers open


def test_by_default_episodes_start_with_the_model_s_open_hand(env):
    env.reset(seed=0)
    assert np.abs(env.sim.hand_qpos()).max() < 0.05


def _red_pixels(frame: np.ndarray) -> int:
    """Pixels of the Lift cube (the only saturated red in the scene)."""
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    return int(((r > 100) & (r > 2 * g) & (r > 2 * b)).sum())


def test_a_narrower_global_field_of_view_magnifies_the_cube_and_leaves_the_model_unchanged():
    env = RobosuiteDexEnv(task="Lift", image_size=64, episode_length=3, global_camera_fovy=None)
    try:
        obs, _ = env.reset(seed=3)
        model = env.sim.env.sim.model
        own = float(model.cam_fovy[model.camera_name2id("agentview")])
        zoomed = env.sim.render_camera("agentview", 64, fovy=25.0)
        assert float(model.cam_fovy[model.camera_name2id("agentview")]) == own == 45.0
        np.testing.assert_array_equal(env.sim.render_camera("agentview", 64), obs["pixels"]["global"])
    finally:
        env.close()
    # (tan 22.5° / tan 12.5°)² ≈ 3.5 times the area in the image
    assert _red_pixels(zoomed) > 2.5 * _red_pixels(obs["pixels"]["global"]) > 0


def test_the_env_renders_the_global_camera_at_the_field_of_view_it_is_given():
    env = RobosuiteDexEnv(task="Lift", image_size=64, episode_length=3, global_camera_fovy=25.0)
    try:
        obs, _ = env.reset(seed=3)
        expected = env.sim.render_camera("agentview", 64, fovy=25.0)
        own = env.sim.render_camera("agentview", 64)
    finally:
        env.close()
    np.testing.assert_array_equal(obs["pixels"]["global"], expected)
    assert np.abs(obs["pixels"]["global"].astype(int) - own).mean() > 10
