"""Bad inputs are reported by file, episode and field and skipped; the good episodes are all converted."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from lerobot_index.converters.convert import EXIT_SKIPPED, convert
from lerobot_index.converters.problems import EpisodeError
from lerobot_index.converters.writer import write_part

from tests.converters.conftest import options


def _add_demo(f: h5py.File, name: str, states: np.ndarray | None, actions: np.ndarray | None, xml: str):
    grp = f["data"].create_group(name)
    grp.attrs["model_file"] = xml
    if states is not None:
        grp.create_dataset("states", data=states)
    if actions is not None:
        grp.create_dataset("actions", data=actions)


@pytest.fixture(scope="module")
def bad_inputs_result(lift_demos, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    mixed = tmp / "mixed.hdf5"
    mixed.write_bytes(lift_demos.read_bytes())
    with h5py.File(mixed, "a") as f:
        demo = f["data/demo_1"]
        states, actions, xml = demo["states"][()], demo["actions"][()], demo.attrs["model_file"]
        nan = actions.copy()
        nan[7, 2] = np.nan
        over = actions.copy()
        over[3, 0] = 3.0
        _add_demo(f, "demo_3", states, nan, xml)
        _add_demo(f, "demo_4", states, None, xml)
        _add_demo(f, "demo_5", states[:-5], actions, xml)
        _add_demo(f, "demo_6", states, over, xml)
    truncated = tmp / "truncated.hdf5"
    truncated.write_bytes(lift_demos.read_bytes()[: lift_demos.stat().st_size // 2])
    not_hdf5 = tmp / "notes.hdf5"
    not_hdf5.write_text("these are not demonstrations\n")
    result = convert([mixed, truncated, not_hdf5], options(tmp / "out", cameras={"global": "agentview"}))
    return result, {"mixed": str(mixed), "truncated": str(truncated), "not_hdf5": str(not_hdf5)}


def _problem(result, file, episode=None):
    matches = [p for p in result.skipped if p.file == file and p.episode == episode]
    assert len(matches) == 1, result.skipped
    return matches[0]


def test_truncated_file_is_reported_by_name_and_skipped(bad_inputs_result):
    result, files = bad_inputs_result
    assert "cannot be opened" in _problem(result, files["truncated"]).reason


def test_non_hdf5_file_is_reported_by_name_and_skipped(bad_inputs_result):
    result, files = bad_inputs_result
    assert "cannot be opened" in _problem(result, files["not_hdf5"]).reason


def test_nan_actions_are_reported_with_episode_field_and_step(bad_inputs_result):
    result, files = bad_inputs_result
    problem = _problem(result, files["mixed"], "demo_3")
    assert problem.field == "actions" and "NaN" in problem.reason and "step 7" in problem.reason


def test_missing_actions_are_reported_with_episode_and_field(bad_inputs_result):
    result, files = bad_inputs_result
    problem = _problem(result, files["mixed"], "demo_4")
    assert problem.field == "actions" and problem.reason == "missing"


def test_mismatched_lengths_are_reported_with_both_lengths(bad_inputs_result):
    result, files = bad_inputs_result
    problem = _problem(result, files["mixed"], "demo_5")
    assert problem.field == "states/actions" and "lengths differ" in problem.reason


def test_actions_outside_the_controller_range_are_reported(bad_inputs_result):
    result, files = bad_inputs_result
    problem = _problem(result, files["mixed"], "demo_6")
    assert problem.field == "actions" and "range" in problem.reason and "step 3" in problem.reason


def test_good_episodes_are_all_converted_and_the_exit_status_is_nonzero(bad_inputs_result):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    result, _ = bad_inputs_result
    assert result.exit_code == EXIT_SKIPPED
    assert [c["episode"] for c in result.report["converted"]] == ["demo_1", "demo_2"]
    assert LeRobotDataset("local/lift", root=result.root, video_backend="pyav").meta.total_episodes == 2


def test_report_file_lists_every_skipped_input(bad_inputs_result):
    import json

    result, _ = bad_inputs_result
    report = json.loads((result.root / "meta/index_conversion_report.json").read_text())
    assert len(report["skipped"]) == 6 and report["verification"]["ok"]


def test_constant_camera_stream_is_an_episode_error_and_leaves_no_part(tmp_path):
    from lerobot_index.converters.writer import contract_features

    from lerobot_index.intent import get_hand_model

    features = contract_features(get_hand_model("fdh6"), {"global": (16, 16, 3)})
    numeric = {
        "observation.state": np.zeros((4, 12), np.float32),
        "observation.hand_history": np.zeros((4, 18), np.float32),
        "action": np.zeros((4, 12), np.float32),
    }
    black = ({"global": np.zeros((16, 16, 3), np.uint8)} for _ in range(4))
    with pytest.raises(EpisodeError, match="constant"):
        write_part(tmp_path / "part", "local/x", 30, features, "robot", "task", numeric, black)
    assert not (tmp_path / "part").exists()
