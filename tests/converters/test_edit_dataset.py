"""γ survives LeRobot's own dataset tools: `lerobot-edit-dataset` (delete episodes) and `dataset_tools`'
split and merge keep the calibration with the `index.gamma` column, and the policy's processor trains on
the dataset's bounds, never silently on the hand's references."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot_index.converters.annotate import annotate_dataset

from lerobot_index.intent import IntentCalibration
from lerobot_index.intent.processor import IntentProcessorStep
from lerobot_index.processor_index import make_index_pre_post_processors
from tests.helpers import TASKS, make_hand_dataset
from tests.policy.factories import small_config


def _load(root: Path, repo_id: str):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def _gamma_by_episode(ds) -> dict[int, np.ndarray]:
    table = ds.hf_dataset.with_format("numpy")
    episodes = np.asarray(table["episode_index"])
    gamma = np.asarray(table["index.gamma"]).reshape(-1)
    return {int(e): gamma[episodes == e] for e in np.unique(episodes)}


def _processor_bounds(ds) -> dict:
    pre, _ = make_index_pre_post_processors(small_config(), dataset_stats=None, dataset_meta=ds.meta)
    step = next(s for s in pre.steps if isinstance(s, IntentProcessorStep))
    return {task: step.bounds_for(task) for task in TASKS}


@pytest.fixture(scope="module")
def annotated(tmp_path_factory):
    base = tmp_path_factory.mktemp("edit")
    make_hand_dataset(base / "src", episodes=4, length=16)
    result = annotate_dataset("local/index_test", base / "src", base / "annotated", progress=False)
    return _load(result.root, "local/index_test_intent"), result.calibration


def test_deleting_episodes_with_lerobot_edit_dataset_keeps_the_calibration(annotated, tmp_path):
    ds, calibration = annotated
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    run = subprocess.run(
        [
            str(Path(sys.executable).parent / "lerobot-edit-dataset"),
            f"--repo_id={ds.repo_id}",
            f"--root={ds.root}",
            "--new_repo_id=local/index_test_deleted",
            f"--new_root={tmp_path / 'deleted'}",
            "--operation.type=delete_episodes",
            "--operation.episode_indices=[1]",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    edited = _load(tmp_path / "deleted", "local/index_test_deleted")
    assert edited.meta.total_episodes == 3
    assert IntentCalibration.load(edited.root).bounds == calibration.bounds
    assert _processor_bounds(edited) == {task: calibration.bounds_for(task) for task in TASKS}
    before, after = _gamma_by_episode(ds), _gamma_by_episode(edited)
    for new, old in enumerate([0, 2, 3]):
        np.testing.assert_array_equal(after[new], before[old])


def test_split_and_merge_keep_the_calibration_and_the_gamma_column(annotated, tmp_path):
    from lerobot.datasets.dataset_tools import merge_datasets, split_dataset

    ds, calibration = annotated
    parts = split_dataset(ds, {"train": [0, 1, 2], "val": [3]}, output_dir=tmp_path / "split")
    for part in parts.values():
        assert IntentCalibration.load(part.root).bounds == calibration.bounds
        assert _processor_bounds(part) == {task: calibration.bounds_for(task) for task in TASKS}
    merged = merge_datasets(
        [parts["train"], parts["val"]],
        output_repo_id="local/index_test_merged",
        output_dir=tmp_path / "merged",
    )
    assert IntentCalibration.load(merged.root).bounds == calibration.bounds
    before, after = _gamma_by_episode(ds), _gamma_by_episode(merged)
    assert before.keys() == after.keys()
    for episode, gamma in before.items():
        np.testing.assert_array_equal(after[episode], gamma)


def test_a_gamma_column_whose_calibration_was_lost_stops_training(annotated, tmp_path):
    import shutil

    ds, _ = annotated
    shutil.copytree(ds.root, tmp_path / "lost")
    info_path = tmp_path / "lost" / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    del info["features"]["index.gamma"]["info"]
    info_path.write_text(json.dumps(info))
    with pytest.raises(ValueError, match=r"lost: field 'index\.gamma' has no γ calibration.*annotate"):
        _processor_bounds(_load(tmp_path / "lost", ds.repo_id))
