"""robomimic-style HDF5 (images already rendered) converts without a simulator, images taken as stored."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from lerobot_index.converters.convert import EXIT_OK, convert
from scipy.spatial.transform import Rotation

from lerobot_index.envs.dex_sim import PALM_DOWN
from lerobot_index.errors import UserError
from lerobot_index.intent import get_hand_model
from tests.converters.conftest import options

T, SIZE = 24, 48


def _smooth_images(rng, shift):
    """Gradients (video codecs keep them nearly exact, unlike noise), one per step."""
    y, x = np.mgrid[0:SIZE, 0:SIZE]
    frames = [
        np.stack([(x * 4 + t * shift) % 256, (y * 4) % 256, np.full_like(x, 40 + 5 * t)], -1)
        for t in range(T)
    ]
    return np.asarray(frames, dtype=np.uint8)


@pytest.fixture(scope="module")
def robomimic_file(tmp_path_factory):
    rng = np.random.default_rng(0)
    path = tmp_path_factory.mktemp("robomimic") / "image.hdf5"
    hand = get_hand_model("fdh6")
    env_args = {
        "env_name": "Lift",
        "type": 1,
        "env_kwargs": {
            "robots": ["GR1FixedLowerBody"],
            "gripper_types": [["FourierRightHand", "FourierLeftHand"]],
            "control_freq": 20,
        },
    }
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps(env_args)
        for d in range(2):
            obs = data.create_group(f"demo_{d}/obs")
            obs["agentview_image"] = _smooth_images(rng, 3 + d)
            obs["robot0_eye_in_right_hand_image"] = _smooth_images(rng, 7)
            obs["robot0_base_to_right_eef_pos"] = np.cumsum(rng.normal(0, 0.01, (T, 3)), 0) + np.array(
                [0.4, -0.2, 0.1]
            )
            rot = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.02, (T, 3)), 0)) * Rotation.from_matrix(
                PALM_DOWN
            )
            obs["robot0_base_to_right_eef_quat_site"] = rot.as_quat()  # xyzw, robosuite's convention
            full = np.zeros((T, len(hand.mjcf_joint_names)))
            full[:, [hand.mjcf_joint_names.index(j) for j in hand.joint_names]] = rng.uniform(0, 1, (T, 6))
            obs["robot0_right_gripper_qpos"] = full
            obs["object"] = rng.normal(0, 0.1, (T, 10))  # robomimic's low-dim object-state
            data[f"demo_{d}/actions"] = rng.uniform(-1, 1, (T, 30))
    return path


@pytest.fixture(scope="module")
def robomimic_converted(robomimic_file, tmp_path_factory):
    import robosuite

    def no_simulator(*args, **kwargs):
        raise AssertionError("robomimic conversion must not build a simulator")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(robosuite, "make", no_simulator)
        return convert([robomimic_file], options(tmp_path_factory.mktemp("rm") / "ds"))


def _rows(root, key, episode=0):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/lift", root=root, video_backend="pyav")
    table = ds.hf_dataset.with_format("numpy")
    index = np.asarray(table["episode_index"])
    return ds, np.stack(table[key])[index == episode]


def test_robomimic_converts_without_a_simulator_at_the_recorded_rate(robomimic_converted):
    assert robomimic_converted.exit_code == EXIT_OK and robomimic_converted.episodes == 2
    assert robomimic_converted.report["fps"] == 20


def test_robomimic_images_are_the_stored_images(robomimic_converted, robomimic_file):
    ds, _ = _rows(robomimic_converted.root, "action")
    frame = ds[5]["observation.images.global"].numpy()  # (3, H, W) in [0, 1]
    with h5py.File(robomimic_file) as f:
        stored = f["data/demo_0/obs/agentview_image"][5]
    assert frame.shape == (3, SIZE, SIZE)
    assert np.abs(frame.transpose(1, 2, 0) * 255 - stored).mean() < 4  # lossy video, same picture


def test_robomimic_state_is_the_base_frame_pose_and_actuated_hand_joints(robomimic_converted, robomimic_file):
    _, state = _rows(robomimic_converted.root, "observation.state")
    hand = get_hand_model("fdh6")
    with h5py.File(robomimic_file) as f:
        obs = f["data/demo_0/obs"]
        pos = obs["robot0_base_to_right_eef_pos"][()]
        rot = Rotation.from_quat(obs["robot0_base_to_right_eef_quat_site"][()]).as_matrix()
        qpos = obs["robot0_right_gripper_qpos"][()]
    np.testing.assert_allclose(state[:, :3], pos, atol=1e-6)
    np.testing.assert_allclose(state[:, 3:6], Rotation.from_matrix(rot @ PALM_DOWN.T).as_rotvec(), atol=1e-5)
    np.testing.assert_allclose(
        state[:, 6:], qpos[:, [hand.mjcf_joint_names.index(j) for j in hand.joint_names]], atol=1e-6
    )


def test_robomimic_actions_are_measured_eef_deltas_and_commanded_hand_joints(
    robomimic_converted, robomimic_file
):
    _, action = _rows(robomimic_converted.root, "action")
    _, state = _rows(robomimic_converted.root, "observation.state")
    with h5py.File(robomimic_file) as f:
        recorded = f["data/demo_0/actions"][()]
    np.testing.assert_allclose(action[:-1, :3], np.diff(state[:, :3], axis=0), atol=1e-6)
    np.testing.assert_allclose(action[-1, :6], 0.0)  # no next_obs stored: the last delta is zero
    hand = get_hand_model("fdh6")
    np.testing.assert_allclose(action[:, 6:], hand.normalized_to_joints(recorded[:, 18:24]), atol=1e-6)


def test_robomimic_environment_state_is_the_stored_object_observation(robomimic_file, tmp_path):
    result = convert([robomimic_file], options(tmp_path / "ds", environment_state="object"))
    assert result.exit_code == EXIT_OK
    for episode in (0, 1):
        ds, env_state = _rows(result.root, "observation.environment_state", episode)
        with h5py.File(robomimic_file) as f:
            stored = f[f"data/demo_{episode}/obs/object"][()]
        np.testing.assert_allclose(env_state, stored, atol=1e-6)
    assert ds.meta.features["observation.environment_state"]["names"][0] == "object_0"


def test_robomimic_files_refuse_the_task_layout_naming_the_field(robomimic_file, tmp_path):
    with pytest.raises(UserError, match=r"--environment-state task.*only in the 'object' layout"):
        convert([robomimic_file], options(tmp_path / "ds", environment_state="task"))


def test_robomimic_episode_without_object_observation_is_reported_and_the_others_convert(
    robomimic_file, tmp_path
):
    path = tmp_path / "partial.hdf5"
    path.write_bytes(robomimic_file.read_bytes())
    with h5py.File(path, "a") as f:
        del f["data/demo_1/obs/object"]
    result = convert([path], options(tmp_path / "ds", environment_state="object"))
    assert result.episodes == 1
    (problem,) = result.skipped
    assert problem.episode == "demo_1" and problem.field == "obs/object" and "missing" in problem.reason


def test_robomimic_episode_with_another_object_observation_size_is_reported(robomimic_file, tmp_path):
    path = tmp_path / "mixed.hdf5"
    path.write_bytes(robomimic_file.read_bytes())
    with h5py.File(path, "a") as f:
        stored = f["data/demo_1/obs/object"][()]
        del f["data/demo_1/obs/object"]
        f["data/demo_1/obs/object"] = stored[:, :7]
    result = convert([path], options(tmp_path / "ds", environment_state="object"))
    assert result.episodes == 1
    (problem,) = result.skipped
    assert (
        problem.episode == "demo_1"
        and problem.field == "obs/object"
        and "7 environment-state" in problem.reason
    )


@pytest.fixture(scope="module")
def robomimic_with_states(lift_demos, tmp_path_factory):
    """The scripted Lift demos as robomimic's `dataset_states_to_obs.py` writes them: `env_args` with the
    recording's env kwargs (controllers included), each demo's `states`, `model_file` and `actions`, and
    rendered camera observations (stand-ins here); no pose observations at all."""
    path = tmp_path_factory.mktemp("robomimic_states") / "lift_robomimic.hdf5"
    rng = np.random.default_rng(1)
    with h5py.File(lift_demos) as src, h5py.File(path, "w") as f:
        info = json.loads(src["data"].attrs["env_info"])
        info.pop("env_name", None)  # robomimic keeps it beside env_kwargs
        env_args = {"env_name": src["data"].attrs["env"], "type": 1, "env_kwargs": info}
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps(env_args)
        for i, name in enumerate(sorted(src["data"])):
            demo = data.create_group(f"demo_{i}")
            demo.attrs["model_file"] = src["data"][name].attrs["model_file"]
            states, actions = src["data"][name]["states"][()], src["data"][name]["actions"][()]
            demo["states"], demo["actions"] = states, actions
            length = len(actions)
            for cam in ("agentview", "robot0_eye_in_right_hand"):
                demo[f"obs/{cam}_image"] = rng.integers(0, 255, (length, SIZE, SIZE, 3), dtype=np.uint8)
    return path


def test_robomimic_with_states_converts_to_the_commanded_actions_of_the_same_recording(
    robomimic_with_states, converted, tmp_path
):
    """The same demos, robomimic's format and robosuite's, give the same kinematic columns."""
    result = convert([robomimic_with_states], options(tmp_path / "ds", environment_state="task"))
    assert result.exit_code == EXIT_OK and result.episodes == 2
    assert "commanded" in result.report["inputs"][0]["actions"]
    for episode in (0, 1):
        for key in ("action", "observation.state", "observation.hand_history", "index.gamma"):
            _, got = _rows(result.root, key, episode)
            _, want = _rows(converted.root, key, episode)
            np.testing.assert_array_equal(got, want, err_msg=f"{key}, episode {episode}")


def test_robomimic_with_states_falls_back_to_observations_without_a_simulator_and_says_so(
    robomimic_with_states, tmp_path, monkeypatch, caplog
):
    from lerobot_index.converters import convert as convert_module
    from lerobot_index.converters import episode_job

    for module in (convert_module, episode_job):  # the reader's choice, and the converter's warning
        monkeypatch.setattr(module, "robosuite_available", lambda: False)
    episode_job.close_readers()
    # This file stores no pose observations, which the fallback needs: each episode is reported.
    with pytest.raises(UserError, match=r"obs/robot0_eef_pos.*needs robot0_base_to_eef_pos"):
        convert([robomimic_with_states], options(tmp_path / "ds"))
    assert "measured pose changes" in caplog.text and "robosuite is not installed" in caplog.text
