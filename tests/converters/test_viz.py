"""`lerobot-index viz` records a converted episode for rerun: cameras, EEF path, hand joints, γ."""

from __future__ import annotations

import pytest

from lerobot_index.analysis.viz import ROLLOUT_ONLY_ENTITIES, record_rollout
from lerobot_index.cli import main
from tests.helpers import rrd_columns, rrd_entities, synthetic_rollout


@pytest.fixture(scope="module")
def dataset_recording(converted, tmp_path_factory):
    out = tmp_path_factory.mktemp("viz") / "episode.rrd"
    args = ["viz", "--repo-id", "local/lift", "--root", str(converted.root), "--episode", "1"]
    assert main([*args, "--output", str(out)]) == 0
    return out


def test_viz_records_every_frame_of_the_episode_with_cameras_path_hand_and_gamma(
    converted, dataset_recording
):
    paths = rrd_entities(dataset_recording)
    assert {"/cameras/global", "/cameras/wrist", "/eef/path", "/intent/gamma", "/intent/aperture_m"} <= paths
    assert sum(p.startswith("/hand/commanded/") for p in paths) == 6
    gamma_rows = len(rrd_columns(dataset_recording, "/intent/gamma", "Scalars:scalars"))
    assert gamma_rows == converted.report["converted"][1]["frames"]


def test_dataset_and_rollout_recordings_share_the_entity_layout(dataset_recording, tmp_path):
    rollout = rrd_entities(record_rollout(tmp_path / "rollout.rrd", **synthetic_rollout(first_reach_step=1)))
    dataset = rrd_entities(dataset_recording)
    assert rollout - dataset == {f"/{e}" for e in ROLLOUT_ONLY_ENTITIES}
    assert dataset <= rollout
