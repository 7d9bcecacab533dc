"""`lerobot-index eval` options that change the evaluated env."""

from __future__ import annotations

import json

from lerobot_index.cli import main


def _first_hand_state(checkpoint, out, *flags: str) -> list[float]:
    args = ["eval", "--policy-path", str(checkpoint), "--output-dir", str(out), "--n-episodes", "1"]
    assert main([*args, "--episode-length", "2", "--max-videos", "0", "--device", "cpu", *flags]) == 0
    return json.loads((out / "episodes.json").read_text())[0]["steps"][0]["hand_q"]


def test_ready_hand_flag_starts_the_evaluated_episodes_with_the_thumb_opposed(index_checkpoint, tmp_path):
    open_start = _first_hand_state(index_checkpoint, tmp_path / "open")
    ready_start = _first_hand_state(index_checkpoint, tmp_path / "ready", "--ready-hand")
    # thumb rotation (last joint) after one control step: the open hand has barely begun to turn it
    assert open_start[5] < 0.5 < 1.4 < ready_start[5]
