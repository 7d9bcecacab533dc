"""Conversions that once went wrong: an episode skipped while writing must not feed γ's calibration, stock
robosuite recordings name no hand, a foreign recording or a hand that never moves must not cost the good
files their conversion, and a converted dataset can be annotated again."""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest
from lerobot_index.converters.annotate import annotate_dataset
from lerobot_index.converters.convert import EXIT_OK, EXIT_SKIPPED, convert

from lerobot_index.errors import UserError
from lerobot_index.intent import IntentCalibration
from tests.converters.conftest import add_unloadable_demo, options


def _table(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/lift", root=root, video_backend="pyav").hf_dataset.with_format("numpy")


def _column(root, key) -> np.ndarray:
    return np.asarray(_table(root)[key])


def _stats(root) -> dict:
    return json.loads((root / "meta" / "stats.json").read_text())


def _env_info(path) -> dict:
    with h5py.File(path) as f:
        return json.loads(f["data"].attrs["env_info"])


def _set_env_info(path, info: dict) -> None:
    with h5py.File(path, "a") as f:
        f["data"].attrs["env_info"] = json.dumps(info)


def test_an_episode_skipped_while_writing_does_not_feed_the_calibration(converted, lift_demos, tmp_path):
    """demo_3 passes the checks (its arrays are fine) but MuJoCo cannot load its model: it is skipped while
    its part is written. Its hand closes fully throughout, which would move the bounds if it counted."""
    mixed = tmp_path / "mixed.hdf5"
    shutil.copy(lift_demos, mixed)
    add_unloadable_demo(mixed)
    result = convert([mixed], options(tmp_path / "out"))
    assert result.exit_code == EXIT_SKIPPED
    assert [(p.episode, p.field) for p in result.skipped] == [("demo_3", "model_file")]
    alone = IntentCalibration.load(converted.root)
    with_skip = IntentCalibration.load(result.root)
    assert with_skip.bounds == alone.bounds
    assert (
        with_skip.extra["frames_per_task"]
        == alone.extra["frames_per_task"]
        == {"lift the red cube": converted.frames}
    )
    for key in ("index.gamma", "index.aperture", "action"):
        np.testing.assert_array_equal(_column(result.root, key), _column(converted.root, key))
    stats, stats_alone = _stats(result.root), _stats(converted.root)
    for key in ("index.gamma", "index.aperture", "action", "observation.state"):
        assert stats[key] == stats_alone[key], key


@pytest.mark.parametrize("gripper_types", [None, "default"])
def test_a_stock_recording_naming_no_hand_converts_with_the_robots_default_hand(
    converted, lift_demos, tmp_path, gripper_types
):
    stock = tmp_path / "stock.hdf5"
    shutil.copy(lift_demos, stock)
    info = _env_info(stock)
    info.pop("gripper_types", None)
    if gripper_types is not None:
        info["gripper_types"] = gripper_types
    _set_env_info(stock, info)
    result = convert([stock], options(tmp_path / "out", cameras={"global": "agentview"}))
    assert result.exit_code == EXIT_OK, result.skipped
    assert result.report["hand"] == "fdh6"
    np.testing.assert_array_equal(_column(result.root, "action"), _column(converted.root, "action"))


@pytest.fixture(scope="module")
def panda_recording(tmp_path_factory):
    """A robosuite Lift recording of a Panda with its parallel gripper (not a hand InDex models)."""
    import robosuite as suite

    env = suite.make(
        "Lift",
        robots="Panda",
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        control_freq=30,
    )
    env.reset()
    states, actions = [], []
    for _ in range(6):
        states.append(env.sim.get_state().flatten())
        actions.append(np.zeros(env.action_dim))
        env.step(actions[-1])
    path = tmp_path_factory.mktemp("panda") / "panda.hdf5"
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["env"] = "Lift"
        data.attrs["env_info"] = json.dumps({"robots": ["Panda"], "control_freq": 30})
        demo = data.create_group("demo_1")
        demo.attrs["model_file"] = env.sim.model.get_xml()
        demo["states"], demo["actions"] = np.asarray(states), np.asarray(actions)
    env.close()
    return path


@pytest.mark.parametrize("hand", [None, "fdh6"])
def test_a_foreign_robot_recording_is_reported_and_the_good_files_convert(
    lift_demos, panda_recording, tmp_path, hand
):
    result = convert(
        [panda_recording, lift_demos], options(tmp_path / "out", hand=hand, cameras={"global": "agentview"})
    )
    assert result.exit_code == EXIT_SKIPPED
    [problem] = result.skipped
    assert problem.file == str(panda_recording) and problem.field == "gripper_types"
    assert "PandaGripper" in problem.reason
    assert [c["episode"] for c in result.report["converted"]] == ["demo_1", "demo_2"]


def test_a_demo_whose_hand_never_moves_converts_beside_the_others(lift_demos, tmp_path):
    still = tmp_path / "still.hdf5"
    shutil.copy(lift_demos, still)
    with h5py.File(still, "a") as f:
        demo = f["data"].create_group("demo_3")
        demo.attrs["model_file"] = f["data/demo_1"].attrs["model_file"]
        demo["states"] = f["data/demo_1/states"][()]
        actions = f["data/demo_1/actions"][()]
        actions[:, -12:] = actions[0, -12:]  # both hands hold their first command
        demo["actions"] = actions
    result = convert([still], options(tmp_path / "out", cameras={"global": "agentview"}))
    assert result.exit_code == EXIT_OK and result.episodes == 3


def test_a_dataset_whose_hand_never_moves_is_refused_before_anything_is_written(lift_demos, tmp_path):
    still = tmp_path / "still.hdf5"
    shutil.copy(lift_demos, still)
    with h5py.File(still, "a") as f:
        for name in ("demo_1", "demo_2"):
            actions = f[f"data/{name}/actions"][()]
            actions[:, -12:] = 0.0
            del f[f"data/{name}/actions"]
            f[f"data/{name}/actions"] = actions
    with pytest.raises(UserError, match="hand never moves"):
        convert([still], options(tmp_path / "out"))
    assert not (tmp_path / "out").exists()


def test_annotating_a_converted_dataset_again_reproduces_its_gamma(converted, tmp_path):
    again = annotate_dataset(
        "local/lift", converted.root, tmp_path / "again", aperture="signed", progress=False
    )
    for key in ("index.gamma", "index.aperture", "action", "observation.state"):
        np.testing.assert_array_equal(_column(again.root, key), _column(converted.root, key))
    assert IntentCalibration.load(again.root).bounds == IntentCalibration.load(converted.root).bounds
    assert not list(tmp_path.glob(".*without_gamma"))  # the scratch copy is gone


def test_annotating_a_converted_dataset_with_other_bounds_replaces_gamma(converted, tmp_path):
    from lerobot_index.intent import IntentBounds

    bounds = IntentBounds(0.02, 0.2)
    again = annotate_dataset("local/lift", converted.root, tmp_path / "again", bounds=bounds, progress=False)
    aperture = _column(again.root, "index.aperture").reshape(-1).astype(np.float64)
    np.testing.assert_allclose(
        _column(again.root, "index.gamma").reshape(-1), bounds.gamma(aperture), atol=1e-6
    )
    assert IntentCalibration.load(again.root).bounds == {"*": bounds}
    assert IntentCalibration.load(converted.root).bounds != {"*": bounds}  # the source keeps its own
