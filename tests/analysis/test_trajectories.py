"""Stochastic rollouts from one nominal initial state, and their phase segmentation."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_index.analysis.trajectories import phases, trajectories


def test_phases_follow_first_contact_and_the_held_grasp():
    steps = [{"step": t, "contacts": int(t >= 4)} for t in range(10)]
    episode = {"steps": steps, "funnel": {"first_grasp_held_step": 7}}
    np.testing.assert_array_equal(phases(episode), [0, 0, 0, 0, 1, 1, 1, 2, 2, 2])


@pytest.mark.slow
def test_rollouts_share_the_initial_state_and_differ_by_policy_noise(index_checkpoint, tmp_path):
    import json

    import matplotlib.image

    summary = trajectories(index_checkpoint, tmp_path, "Lift", n_rollouts=3, episode_length=10)
    episodes = json.loads((tmp_path / "episodes.json").read_text())
    assert summary["rollouts"] == 3
    assert all(e["initial"] == episodes[0]["initial"] for e in episodes)
    assert len({json.dumps(e["steps"][-1]["eef_pos"]) for e in episodes}) == 3
    image = matplotlib.image.imread(tmp_path / "trajectories.png")
    assert image.shape[1] > 800 and image[..., :3].std() > 0.05
