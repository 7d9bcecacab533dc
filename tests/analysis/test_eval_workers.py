"""`lerobot-index eval --workers N`: episodes shared among processes give the records of one process."""

from __future__ import annotations

import json

import pytest

from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy

EPISODES, LENGTH = 3, 8


def _records(checkpoint, out, workers: int) -> list[dict]:
    evaluate_policy(
        EvalSettings(
            checkpoint,
            out,
            ["Lift"],
            n_episodes=EPISODES,
            episode_length=LENGTH,
            max_videos=1,
            workers=workers,
        )
    )
    return json.loads((out / "episodes.json").read_text())


@pytest.mark.slow
def test_two_workers_write_the_records_of_one_in_episode_order(index_checkpoint, tmp_path):
    one = _records(index_checkpoint, tmp_path / "one", 1)
    two = _records(index_checkpoint, tmp_path / "two", 2)
    assert [e["episode"] for e in two] == list(range(EPISODES))
    assert two == one
    assert (tmp_path / "two" / two[0]["video"]).is_file()
