"""The backport of LeRobot 0.7's per-column delta queries (`lerobot_index.lerobot_compat`)."""

from __future__ import annotations

import pytest
import torch
from datasets.features.image import Image
from lerobot.datasets.dataset_reader import DatasetReader
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_index import lerobot_compat
from tests.helpers import make_hand_dataset

HORIZON = 8
CAMERAS = 2


@pytest.fixture(scope="module")
def image_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("png_dataset") / "ds"
    make_hand_dataset(root, episodes=2, length=12, image_size=16, policy_features=True, camera_dtype="image")
    return LeRobotDataset(
        "local/index_test", root=root, delta_timestamps={"action": [i / 30 for i in range(HORIZON)]}
    )


def _items(dataset, query) -> list[dict]:
    original = DatasetReader._query_hf_dataset
    DatasetReader._query_hf_dataset = query
    try:
        return [dataset[i] for i in range(len(dataset))]
    finally:
        DatasetReader._query_hf_dataset = original


def test_plugin_import_installs_the_per_column_query_on_lerobot_0_6():
    assert DatasetReader._query_hf_dataset is lerobot_compat._query_hf_dataset_by_column


def test_per_column_query_returns_the_items_lerobot_itself_returns(image_dataset):
    ours = _items(image_dataset, lerobot_compat._query_hf_dataset_by_column)
    lerobot = _items(image_dataset, DatasetReader._lerobot_query_hf_dataset)
    assert len(ours) == len(lerobot) == 24
    for a, b in zip(ours, lerobot, strict=True):
        assert a.keys() == b.keys()
        for key, value in a.items():
            if isinstance(value, torch.Tensor):
                torch.testing.assert_close(value, b[key], rtol=0, atol=0, msg=key)
            else:
                assert value == b[key], key
    # the chunk runs past the episode's end: padded as LeRobot pads it
    assert ours[11]["action_is_pad"].sum() == HORIZON - 1


def test_per_column_query_decodes_only_the_sample_s_own_frames(image_dataset, monkeypatch):
    decodes = []
    decode = Image.decode_example
    monkeypatch.setattr(
        Image, "decode_example", lambda self, *a, **kw: decodes.append(1) or decode(self, *a, **kw)
    )
    _items(image_dataset, lerobot_compat._query_hf_dataset_by_column)
    ours = len(decodes)
    decodes.clear()
    _items(image_dataset, DatasetReader._lerobot_query_hf_dataset)
    assert ours == 24 * CAMERAS  # one frame per camera per sample
    assert len(decodes) > ours * HORIZON / 2  # LeRobot 0.6 also decodes the chunk rows' frames


def test_opt_out_leaves_lerobot_s_query_in_place(monkeypatch):
    original = DatasetReader._lerobot_query_hf_dataset
    monkeypatch.setattr(DatasetReader, "_query_hf_dataset", original)
    monkeypatch.setenv(lerobot_compat.OPT_OUT_ENV, "1")
    assert lerobot_compat.install_delta_query_fix() is False
    assert DatasetReader._query_hf_dataset is original
