"""robosuite demo.hdf5 -> LeRobotDataset: what the converted data means, checked independently."""

from __future__ import annotations

import json
from contextlib import contextmanager

import h5py
import numpy as np
import pytest
from lerobot_index.converters.convert import EXIT_OK, convert, push
from scipy.spatial.transform import Rotation

from lerobot_index.envs.tasks import TASK_STATE_NAMES
from lerobot_index.errors import UserError
from lerobot_index.intent import IntentCalibration, get_hand_model
from tests.converters.conftest import FOREIGN_ROBOSUITE, IMAGE_SIZE, options


def _load(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/lift", root=root, video_backend="pyav")


def _column(ds, key):
    return np.stack(ds.hf_dataset.with_format("numpy")[key])


def _episode_rows(ds, key, episode):
    index = np.asarray(ds.hf_dataset.with_format("numpy")["episode_index"])
    return _column(ds, key)[index == episode]


def _source_lengths(path):
    with h5py.File(path) as f:
        return [len(f["data"][d]["actions"]) for d in sorted(f["data"], key=lambda n: int(n.split("_")[1]))]


def test_converted_dataset_loads_with_one_row_and_frame_per_recorded_step(converted, lift_demos):
    ds = _load(converted.root)
    lengths = _source_lengths(lift_demos)
    assert converted.exit_code == EXIT_OK
    assert ds.meta.total_episodes == len(lengths)
    assert [int(ds.meta.episodes[i]["length"]) for i in range(len(lengths))] == lengths
    last = ds[len(ds) - 1]  # decodes the last video frame of both cameras
    assert last["observation.images.global"].shape == (3, IMAGE_SIZE, IMAGE_SIZE)
    assert converted.report["verification"]["ok"], converted.report["verification"]


def test_actions_equal_an_independent_conversion_of_the_recorded_robosuite_actions(converted, lift_demos):
    """Recompute the contract action from the file alone with raw robosuite/MuJoCo calls: arm input × the
    controller's output_max (from env_info), rotated from the OSC site frame to robot0_base; hand input
    through the gripper's own `format_action` and the actuators' ctrlrange, read at each named joint."""
    import robosuite as suite

    with h5py.File(lift_demos) as f:
        info = json.loads(f["data"].attrs["env_info"])
        demo = f["data/demo_1"]
        states, actions = demo["states"][()], demo["actions"][()]
        env = suite.make(**info, has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False)
        env.reset()
        env.reset_from_xml_string(env.edit_model_xml(demo.attrs["model_file"]))
    output_max = np.asarray(info["controller_configs"]["body_parts"]["right"]["output_max"], dtype=float)
    split = env.robots[0].composite_controller._action_split_indexes
    gripper = env.robots[0].gripper["right"]
    model = env.sim.model
    actuators = [model.actuator_name2id(a) for a in gripper.actuators]
    low, high = model.actuator_ctrlrange[actuators].T
    joint_actuator = [
        next(k for k, a in enumerate(actuators) if model.actuator_trnid[a, 0] == model.joint_name2id(name))
        for name in (gripper.naming_prefix + j for j in get_hand_model("fdh6").joint_names)
    ]
    expected = np.zeros((len(actions), 12))
    for t, (state, action) in enumerate(zip(states, actions, strict=True)):
        env.sim.set_state_from_flattened(state)
        env.sim.forward()
        osc_to_base = env.sim.data.get_body_xmat("robot0_base").T @ env.sim.data.get_site_xmat(
            "robot0_right_center"
        )
        arm = action[slice(*split["right"])] * output_max
        expected[t, :3] = osc_to_base @ arm[:3]
        expected[t, 3:6] = osc_to_base @ arm[3:]
        formatted = gripper.format_action(action[slice(*split["right_gripper"])])
        ctrl = (high + low) / 2 + (high - low) / 2 * formatted
        expected[t, 6:] = ctrl[joint_actuator]
    env.close()
    got = _episode_rows(_load(converted.root), "action", 0)
    np.testing.assert_allclose(got, expected, atol=1e-5)


def test_gamma_column_is_the_intent_api_gamma_of_the_action_hand_joints(converted):
    ds = _load(converted.root)
    calibration = IntentCalibration.load(converted.root)
    action = _column(ds, "action").astype(np.float64)
    aperture = get_hand_model("fdh6").aperture(action[:, 6:12], calibration.aperture)
    expected = calibration.bounds_for("lift the red cube").gamma(aperture)
    np.testing.assert_allclose(_column(ds, "index.gamma").reshape(-1), expected, atol=1e-5)
    np.testing.assert_allclose(_column(ds, "index.aperture").reshape(-1), aperture, atol=1e-6)


def test_hand_history_holds_the_last_three_measured_hand_states_oldest_first(converted):
    ds = _load(converted.root)
    hand = _episode_rows(ds, "observation.state", 0)[:, 6:12]
    history = _episode_rows(ds, "observation.hand_history", 0)
    np.testing.assert_array_equal(history[0], np.tile(hand[0], 3))  # edge-padded at the start
    np.testing.assert_array_equal(history[5], np.concatenate([hand[3], hand[4], hand[5]]))


def test_state_is_measured_from_the_replayed_simulator_state(converted, lift_demos):
    """observation.state's hand part is the recorded qpos of the actuated hand joints."""
    import mujoco

    with h5py.File(lift_demos) as f:
        demo = f["data/demo_1"]
        model = mujoco.MjModel.from_xml_string(
            demo.attrs["model_file"].replace(FOREIGN_ROBOSUITE, _robosuite_dir())
        )
        states = demo["states"][()]
    hand = get_hand_model("fdh6")
    adr = [model.jnt_qposadr[model.joint(f"gripper0_right_{j}").id] for j in hand.joint_names]
    state = _episode_rows(_load(converted.root), "observation.state", 0)
    np.testing.assert_allclose(state[:, 6:12], states[:, 1 + np.asarray(adr)], atol=1e-6)


def _robosuite_dir() -> str:
    import os

    import robosuite

    return os.path.dirname(robosuite.__file__)


def test_recording_from_another_machine_converts_with_its_asset_paths_rewritten(converted, lift_demos):
    with h5py.File(lift_demos) as f:
        assert FOREIGN_ROBOSUITE in f["data/demo_1"].attrs["model_file"]
    assert converted.episodes == 2 and not converted.skipped


def test_calibration_and_card_say_how_the_dataset_was_made(converted, lift_demos):
    calibration = IntentCalibration.load(converted.root).to_dict()
    assert calibration["hand"] == "fdh6" and calibration["aperture"] == "signed"
    assert calibration["extra"]["sources"][0]["sha256"] == converted.report["inputs"][0]["sha256"]
    card = (converted.root / "README.md").read_text()
    assert converted.report["inputs"][0]["sha256"] in card and "lerobot-index convert" in card


def test_absolute_arm_controller_recording_gets_eef_deltas_from_consecutive_states(demo_copy, tmp_path):
    with h5py.File(demo_copy, "a") as f:
        info = json.loads(f["data"].attrs["env_info"])
        info["controller_configs"]["body_parts"]["right"]["input_type"] = "absolute"
        f["data"].attrs["env_info"] = json.dumps(info)
    result = convert([demo_copy], options(tmp_path / "abs", episodes=[0], cameras={"global": "agentview"}))
    ds = _load(result.root)
    state, action = _column(ds, "observation.state"), _column(ds, "action")
    np.testing.assert_allclose(action[:-1, :3], state[1:, :3] - state[:-1, :3], atol=1e-6)
    rot = Rotation.from_rotvec(state[:, 3:6].astype(np.float64)).as_matrix()
    delta = Rotation.from_matrix(rot[1:] @ np.transpose(rot[:-1], (0, 2, 1))).as_rotvec()
    np.testing.assert_allclose(action[:-1, 3:6], delta, atol=1e-5)


def test_push_to_hub_uploads_the_folder_resumably_with_our_card_and_lerobots_version_tag(
    converted, monkeypatch
):
    from huggingface_hub import HfApi
    from lerobot.datasets.dataset_metadata import CODEBASE_VERSION

    calls = []
    for name in ("create_repo", "create_branch", "upload_large_folder", "delete_tag", "create_tag"):
        monkeypatch.setattr(HfApi, name, lambda self, *a, _name=name, **kw: calls.append((_name, kw)))
    push(converted.root, options(converted.root, push_to_hub=True, private=True, branch="v1"))
    made = dict(calls)
    assert [name for name, _ in calls] == [
        "create_repo",
        "create_branch",
        "upload_large_folder",
        "delete_tag",
        "create_tag",
    ]
    upload = made["upload_large_folder"]
    assert upload["folder_path"] == converted.root and upload["repo_type"] == "dataset"
    assert upload["revision"] == "v1" and upload["private"] is True
    assert made["create_tag"] == {
        "repo_id": "local/lift",
        "repo_type": "dataset",
        "tag": CODEBASE_VERSION,
        "revision": "v1",
    }
    card = (converted.root / "README.md").read_text()  # uploaded with the folder: the Hub's card
    assert converted.report["inputs"][0]["sha256"] in card


def test_existing_dataset_at_root_is_never_overwritten(converted):
    before = sorted(p.relative_to(converted.root) for p in converted.root.rglob("*"))
    with pytest.raises(FileExistsError, match="never overwritten"):
        convert([converted.report["inputs"][0]["path"]], options(converted.root))
    assert sorted(p.relative_to(converted.root) for p in converted.root.rglob("*")) == before


def test_recording_control_rate_becomes_the_dataset_fps(demo_copy, tmp_path):
    with h5py.File(demo_copy, "a") as f:
        info = json.loads(f["data"].attrs["env_info"])
        f["data"].attrs["env_info"] = json.dumps({**info, "control_freq": 20})
    result = convert([demo_copy], options(tmp_path / "20hz", episodes=[0], cameras={"global": "agentview"}))
    assert result.report["fps"] == 20 and _load(result.root).meta.fps == 20


def test_fps_that_contradicts_the_recording_rate_is_reported_not_applied(lift_demos, tmp_path):
    with pytest.raises(UserError, match="recorded at 30 Hz, dataset is 20 fps"):
        convert([lift_demos], options(tmp_path / "wrong", fps=20))


def test_camera_missing_from_the_recording_is_reported_with_the_available_ones(lift_demos, tmp_path):
    result = convert([lift_demos], options(tmp_path / "nocam", episodes=[0], cameras={"global": "nope"}))
    (problem,) = result.skipped
    assert problem.field == "cameras" and "agentview" in problem.reason and result.episodes == 0


def test_png_frame_conversion_holds_the_video_conversion_s_frames_up_to_codec_error(
    converted, lift_demos, tmp_path
):
    result = convert([lift_demos], options(tmp_path / "png", use_videos=False))
    assert result.exit_code == EXIT_OK and result.report["verification"]["ok"]
    png, video = _load(result.root), _load(converted.root)
    assert png.meta.video_keys == [] and png.meta.camera_keys == video.meta.camera_keys
    assert len(png) == len(video)
    for i in (0, len(png) // 2, len(png) - 1):
        for key in video.meta.camera_keys:
            # AV1 at crf 30 is lossy; the PNG frames are the renderer's exactly
            error = (png[i][key] - video[i][key]).abs().mean()
            assert error < 0.03, (i, key, float(error))
    np.testing.assert_array_equal(_column(png, "action"), _column(video, "action"))


@contextmanager
def _eval_env_at_first_demo_start(lift_demos, **env_kwargs):
    """(env, reset observation) of the robosuite_dex env reset as the file's first demo was recorded."""
    from lerobot_index.envs.gym_env import RobosuiteDexEnv

    with h5py.File(lift_demos) as f:
        seed = int(f["data/demo_1"].attrs["index_seed"])
        ready_hand = bool(f["data"].attrs["index_ready_hand"])
    env = RobosuiteDexEnv(
        task="Lift", image_size=IMAGE_SIZE, episode_length=3, ready_hand=ready_hand, **env_kwargs
    )
    try:
        obs, _ = env.reset(seed=seed)
        yield env, obs
    finally:
        env.close()


def test_converted_frames_are_the_frames_the_eval_env_renders_from_the_same_initial_state(
    converted, lift_demos
):
    with _eval_env_at_first_demo_start(lift_demos) as (env, obs):
        zoomed = env.sim.render_camera(env.cameras["global"], IMAGE_SIZE, fovy=25.0)
    first = _load(converted.root)[0]
    for role, frame in obs["pixels"].items():
        stored = first[f"observation.images.{role}"].permute(1, 2, 0).numpy()
        # AV1 at crf 30 is lossy (see the PNG test): equal up to codec error
        assert np.abs(stored - frame / 255.0).mean() < 0.03, role
    # a camera rendered at another field of view would not pass
    stored = first["observation.images.global"].permute(1, 2, 0).numpy()
    assert np.abs(stored - zoomed / 255.0).mean() > 0.1


def test_conversion_report_records_the_field_of_view_each_camera_was_rendered_with(converted):
    from lerobot_index.envs.gym_env import DEFAULT_CAMERA_FOVY

    assert converted.report["options"]["camera_fovy"] == DEFAULT_CAMERA_FOVY


def test_a_camera_fovy_option_renders_the_converted_frames_at_that_field_of_view(lift_demos, tmp_path):
    fovy = {"global": 25.0, "wrist": None}
    result = convert(
        [lift_demos], options(tmp_path / "zoom", episodes=[0], use_videos=False, camera_fovy=fovy)
    )
    assert result.exit_code == EXIT_OK and result.report["options"]["camera_fovy"] == fovy
    with _eval_env_at_first_demo_start(lift_demos, global_camera_fovy=25.0) as (_, obs):
        pass
    first = _load(result.root)[0]
    for role, frame in obs["pixels"].items():
        stored = (first[f"observation.images.{role}"].permute(1, 2, 0).numpy() * 255).round()
        # PNG frames are the renderer's pixels: equal up to one intensity level (a few stray pixels)
        difference = np.abs(stored - frame)
        assert difference.max() <= 1 and (difference > 0).mean() < 0.001, role


@pytest.mark.parametrize("layout", ["object", "task"])
def test_environment_state_is_what_the_eval_env_observes_from_the_same_state_in_its_layout(
    lift_demos, tmp_path, layout
):
    result = convert(
        [lift_demos], options(tmp_path / "es", episodes=[0], use_videos=False, environment_state=layout)
    )
    assert result.exit_code == EXIT_OK
    ds = _load(result.root)
    with _eval_env_at_first_demo_start(lift_demos, use_cameras=False, environment_state=layout) as (env, obs):
        names = env.sim.object_state_names() if layout == "object" else list(TASK_STATE_NAMES)
    np.testing.assert_allclose(
        ds[0]["observation.environment_state"].numpy(), obs["environment_state"], atol=1e-6
    )
    assert ds.meta.features["observation.environment_state"]["names"] == names


def test_environment_state_is_written_only_when_asked_for(converted):
    assert "observation.environment_state" not in _load(converted.root).meta.features
