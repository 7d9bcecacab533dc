"""`lerobot-index eval` renders the cameras only at the steps whose frames the policy reads."""

from __future__ import annotations

import json

import pytest
import torch

from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy, reads_next_frame
from lerobot_index.envs.dex_sim import DexSim
from tests.policy.factories import observation, small_policy

LENGTH = 14  # re-plans at steps 0, 6, 12 with n_action_steps = 6


def _records(checkpoint, out, skip: bool) -> list[dict]:
    settings = EvalSettings(
        checkpoint, out, ["Lift"], n_episodes=2, episode_length=LENGTH, max_videos=0, skip_unread_renders=skip
    )
    evaluate_policy(settings)
    return json.loads((out / "episodes.json").read_text())


def test_a_chunking_policy_reads_the_frame_after_its_queue_runs_empty():
    policy = small_policy(n_action_steps=3)
    policy.eval()
    policy.reset()
    reads = []
    with torch.no_grad():
        for _ in range(6):
            policy.select_action(observation(batch_size=1))
            reads.append(reads_next_frame(policy))
    assert reads == [False, False, True, False, False, True]


def test_skipping_unread_renders_leaves_the_episode_records_unchanged(index_checkpoint, tmp_path):
    rendered = _records(index_checkpoint, tmp_path / "every_step", skip=False)
    skipped = _records(index_checkpoint, tmp_path / "skipping", skip=True)
    assert skipped == rendered


@pytest.mark.parametrize(("skip", "renders_per_camera"), [(True, 1 + 2), (False, 1 + LENGTH)])
def test_the_cameras_are_rendered_at_reset_and_at_each_frame_the_policy_reads(
    index_checkpoint, tmp_path, monkeypatch, skip, renders_per_camera
):
    calls = []
    render = DexSim.render_camera
    monkeypatch.setattr(
        DexSim, "render_camera", lambda self, cam, *args: calls.append(cam) or render(self, cam, *args)
    )
    _records(index_checkpoint, tmp_path, skip)
    per_camera = {cam: calls.count(cam) for cam in set(calls)}
    # per episode: the reset frame (gymnasium's vector env resets a finished env on the step after, which
    # never comes) and the frames after steps 5 and 11, read by the re-plans at steps 6 and 12
    assert per_camera == dict.fromkeys(per_camera, 2 * renders_per_camera)
    assert len(per_camera) == 2
