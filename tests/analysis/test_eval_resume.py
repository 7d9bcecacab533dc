"""An interrupted `lerobot-index eval` run again keeps the episodes it finished and gives the records of one
uninterrupted run; other settings or a changed checkpoint start over."""

from __future__ import annotations

import json
import shutil

import pytest

from lerobot_index.analysis import evaluate
from lerobot_index.analysis.eval_progress import PARTIAL_DIR, EpisodeProgress, checkpoint_digest, episode_key
from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy

EPISODES, LENGTH = 3, 8


def _settings(checkpoint, out, **overrides) -> EvalSettings:
    given = dict(n_episodes=EPISODES, episode_length=LENGTH, max_videos=1, workers=1)
    return EvalSettings(checkpoint, out, ["Lift"], **{**given, **overrides})


def _records(out) -> list[dict]:
    return json.loads((out / "episodes.json").read_text())


@pytest.mark.slow
def test_an_interrupted_eval_runs_only_the_rest_and_writes_the_uninterrupted_records(
    index_checkpoint, tmp_path, monkeypatch
):
    evaluate_policy(_settings(index_checkpoint, tmp_path / "whole"))
    real = evaluate._run_episodes

    def killed_after_one(settings, jobs):
        real(settings, jobs[:1])
        raise KeyboardInterrupt

    monkeypatch.setattr(evaluate, "_run_episodes", killed_after_one)
    with pytest.raises(KeyboardInterrupt):
        evaluate_policy(_settings(index_checkpoint, tmp_path / "resumed"))
    assert not (tmp_path / "resumed" / "episodes.json").exists()

    ran = []

    def counted(settings, jobs):
        ran.extend(jobs)
        return real(settings, jobs)

    monkeypatch.setattr(evaluate, "_run_episodes", counted)
    evaluate_policy(_settings(index_checkpoint, tmp_path / "resumed"))
    assert ran == [("Lift", 1), ("Lift", 2)]
    assert _records(tmp_path / "resumed") == _records(tmp_path / "whole")
    assert (tmp_path / "resumed" / _records(tmp_path / "resumed")[0]["video"]).is_file()
    assert not (tmp_path / "resumed" / PARTIAL_DIR).exists()


def _fake_checkpoint(folder):
    folder.mkdir()
    (folder / "config.json").write_text('{"type": "index"}')
    (folder / "model.safetensors").write_bytes(b"weights")
    return folder


def test_the_key_holds_what_shapes_a_record_and_not_how_episodes_are_shared(tmp_path):
    checkpoint = _fake_checkpoint(tmp_path / "ckpt")
    key = episode_key(_settings(checkpoint, tmp_path / "a"))
    same = _settings(checkpoint, tmp_path / "b", workers=2, n_episodes=50)
    assert episode_key(same) == key
    assert episode_key(_settings(checkpoint, tmp_path / "a", policy_overrides={"gamma_shift": 6})) != key
    assert episode_key(_settings(checkpoint, tmp_path / "a", seed=2000)) != key
    (checkpoint / "model.safetensors").write_bytes(b"retrained")
    assert episode_key(_settings(checkpoint, tmp_path / "a")) != key


def test_checkpoint_digest_reads_every_file_by_name_and_content(tmp_path):
    checkpoint = _fake_checkpoint(tmp_path / "ckpt")
    before = checkpoint_digest(checkpoint)
    shutil.copytree(checkpoint, tmp_path / "copy")
    assert checkpoint_digest(tmp_path / "copy") == before
    (checkpoint / "config.json").rename(checkpoint / "other.json")
    assert checkpoint_digest(checkpoint) != before


def test_finished_episodes_of_another_key_are_dropped(tmp_path):
    progress = EpisodeProgress(tmp_path)
    assert progress.start({"seed": 1000}) == {}
    progress.add({"task": "Lift", "episode": 0, "success": True})
    progress.add({"task": "Stack", "episode": 3, "success": False})
    assert progress.start({"seed": 1000}) == {
        ("Lift", 0): {"task": "Lift", "episode": 0, "success": True},
        ("Stack", 3): {"task": "Stack", "episode": 3, "success": False},
    }
    assert progress.start({"seed": 2000}) == {}
    assert progress.start({"seed": 1000}) == {}
    progress.clear()
    assert not (tmp_path / PARTIAL_DIR).exists()
