"""`lerobot-index viz` records a converted episode for rerun: cameras, EEF path, hand joints, γ."""

from __future__ import annotations

import warnings

from lerobot_index.cli import main


def test_viz_records_every_frame_of_the_episode_with_cameras_path_hand_and_gamma(converted, tmp_path):
    out = tmp_path / "episode.rrd"
    args = ["viz", "--repo-id", "local/lift", "--root", str(converted.root), "--episode", "1"]
    assert main([*args, "--output", str(out)]) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # rerun's reader API is moving
        import rerun.recording

        recording = rerun.recording.load_recording(out)
    paths = {c.entity_path for c in recording.schema().component_columns()}
    assert {"/cameras/global", "/cameras/wrist", "/eef/path", "/intent/gamma", "/intent/aperture_m"} <= paths
    assert sum(p.startswith("/hand/commanded/") for p in paths) == 6
    gamma_rows = sum(chunk.num_rows for chunk in recording.chunks() if chunk.entity_path == "/intent/gamma")
    assert gamma_rows == converted.report["converted"][1]["frames"]
