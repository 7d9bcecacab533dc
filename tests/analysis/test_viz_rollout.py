"""Rerun recordings of policy rollouts (`lerobot-index eval --max-recordings`, `viz --policy.path`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy
from lerobot_index.analysis.viz import hand_joint_names, record_rollout
from lerobot_index.cli import main
from tests.helpers import rrd_columns, synthetic_rollout

LENGTH, SEED = 14, 1000
SCALARS = "Scalars:scalars"


@pytest.fixture(scope="module")
def recorded(index_checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval_recorded")
    settings = dict(n_episodes=1, seed=SEED, episode_length=LENGTH, max_videos=0, max_recordings=1)
    evaluate_policy(EvalSettings(index_checkpoint, out, ["Lift"], **settings))
    (episode,) = json.loads((out / "episodes.json").read_text())
    return out / episode["recording"], episode


def scalars(path, entity) -> dict[int, float]:
    return {frame: values[0] for frame, values in rrd_columns(path, entity, SCALARS).items()}


def executed(gamma_chunks: list[dict], step: int) -> float:
    """γ̂ executed at `step`: entry step - q of the chunk predicted at the latest query q <= step."""
    query = max((c for c in gamma_chunks if c["step"] <= step), key=lambda c: c["step"])
    return query["gamma_hat"][step - query["step"]]


@pytest.mark.slow
def test_eval_writes_the_recording_it_links_in_the_episode_record(recorded):
    path, episode = recorded
    assert episode["recording"] == "recordings/Lift/eval_episode_0.rrd"
    assert path.stat().st_size > 10_000


@pytest.mark.slow
def test_rollout_recording_has_one_frame_per_control_step(recorded):
    path, episode = recorded
    steps = list(range(len(episode["steps"])))
    assert len(steps) == LENGTH
    joint = hand_joint_names("fdh6")[0]
    for entity, column in (
        ("/cameras/global", "Image:buffer"),
        ("/cameras/wrist", "Image:buffer"),
        ("/eef/position", "Points3D:positions"),
        (f"/hand/commanded/{joint}", SCALARS),
        ("/intent/gamma", SCALARS),
        ("/intent/measured/gamma", SCALARS),
        ("/intent/gamma_hat", SCALARS),
        ("/funnel/contacts", SCALARS),
    ):
        assert list(rrd_columns(path, entity, column)) == steps, entity


@pytest.mark.slow
def test_recorded_gamma_hat_is_the_chunk_entry_the_policy_executes(recorded):
    path, episode = recorded
    chunks = episode["gamma_chunks"]
    assert len(chunks) >= 2  # a re-plan inside the episode: the switch to the new chunk is checked too
    expected = [executed(chunks, t) for t in range(len(episode["steps"]))]
    np.testing.assert_allclose(list(scalars(path, "/intent/gamma_hat").values()), expected, atol=1e-12)


@pytest.mark.slow
def test_frame_t_holds_the_state_the_policy_acted_on_at_step_t(recorded):
    path, episode = recorded
    positions = rrd_columns(path, "/eef/position", "Points3D:positions")
    pinky = scalars(path, f"/hand/measured/{hand_joint_names('fdh6')[0]}")
    for t, step in enumerate(episode["steps"][:-1]):  # the state after step t is observed at frame t + 1
        np.testing.assert_allclose(positions[t + 1][0], step["eef_pos"], atol=2e-5)
        assert pinky[t + 1] == pytest.approx(step["hand_q"][0], abs=1e-4)


@pytest.mark.slow
def test_measured_gamma_is_the_checkpoints_calibration_of_the_measured_hand(recorded):
    from lerobot_index.intent import get_hand_model
    from lerobot_index.processor_index import reference_calibration

    path, episode = recorded
    hand = get_hand_model("fdh6")
    bounds = reference_calibration("fdh6").bounds_for("*")  # the test checkpoint trained without a dataset
    q = np.array([s["hand_q"] for s in episode["steps"][:-1]])
    expected = bounds.gamma(hand.aperture(q))
    recorded_gamma = scalars(path, "/intent/measured/gamma")
    np.testing.assert_allclose([recorded_gamma[t + 1] for t in range(len(q))], expected, atol=2e-3)


@pytest.mark.slow
def test_recording_leaves_the_rollout_unchanged(recorded, index_checkpoint, tmp_path):
    _, episode = recorded
    evaluate_policy(
        EvalSettings(
            index_checkpoint, tmp_path, ["Lift"], n_episodes=1, seed=SEED, episode_length=LENGTH, max_videos=0
        )
    )
    (plain,) = json.loads((tmp_path / "episodes.json").read_text())
    assert plain["steps"] == episode["steps"]
    assert plain["gamma_chunks"] == episode["gamma_chunks"]
    assert not (tmp_path / "recordings").exists()


@pytest.mark.slow
def test_viz_policy_path_records_the_seeded_eval_episode(recorded, index_checkpoint, tmp_path):
    _, episode = recorded
    out = tmp_path / "rollout.rrd"
    args = ["viz", "--policy.path", str(index_checkpoint), "--task", "Lift", "--seed", str(SEED)]
    assert main([*args, "--episode-length", str(LENGTH), "--output", str(out)]) == 0
    expected = [executed(episode["gamma_chunks"], t) for t in range(LENGTH)]
    np.testing.assert_allclose(list(scalars(out, "/intent/gamma_hat").values()), expected, atol=1e-12)


def test_funnel_events_are_logged_at_the_step_they_happen(tmp_path):
    rollout = synthetic_rollout(n=8, first_reach_step=2, first_grasp_step=3, first_grasp_held_step=6)
    path = record_rollout(tmp_path / "r.rrd", **rollout)
    events = rrd_columns(path, "/funnel/events", "TextLog:text")
    assert {t: [text.split(":")[0] for text in texts] for t, texts in events.items()} == {
        2: ["reach"],
        3: ["grasp"],
        6: ["grasp held"],
    }


def test_record_rollout_refuses_states_of_another_length(tmp_path):
    rollout = synthetic_rollout(n=6)
    rollout["states"] = rollout["states"][:-1]
    with pytest.raises(ValueError, match="rollout of 6 steps but 5 states"):
        record_rollout(tmp_path / "r.rrd", **rollout)
