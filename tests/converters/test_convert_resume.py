"""Crash safety: a killed or interrupted conversion resumes into the dataset an uninterrupted run writes;
parallel workers write the same dataset as one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from lerobot_index.converters import episode_job
from lerobot_index.converters.convert import EXIT_INTERRUPTED, EXIT_OK, STAGING_DIR, convert

from tests.converters.conftest import convert_cli, options


def _snapshot(root) -> dict:
    """Everything a user of the dataset sees: rows, frames per episode, decoded frame, stats."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/lift", root=root, video_backend="pyav")
    table = ds.hf_dataset.with_format("numpy")
    return {
        "rows": {
            k: np.stack(table[k]) for k in ("action", "observation.state", "index.gamma", "episode_index")
        },
        "lengths": [int(ds.meta.episodes[i]["length"]) for i in range(ds.meta.total_episodes)],
        "last_frame": ds[len(ds) - 1]["observation.images.wrist"].numpy(),
        "stats": json.loads((root / "meta/stats.json").read_text()),
    }


def assert_same_dataset(a, b) -> None:
    sa, sb = _snapshot(a), _snapshot(b)
    assert sa["lengths"] == sb["lengths"]
    for key in sa["rows"]:
        np.testing.assert_array_equal(sa["rows"][key], sb["rows"][key], err_msg=key)
    np.testing.assert_allclose(sa["last_frame"], sb["last_frame"], atol=2 / 255)
    for feature, stats in sa["stats"].items():
        for name, value in stats.items():
            np.testing.assert_allclose(
                value, sb["stats"][feature][name], rtol=1e-6, err_msg=f"{feature}.{name}"
            )


@pytest.mark.slow
def test_sigkill_then_resume_equals_an_uninterrupted_conversion(lift_demos, converted, tmp_path):
    root = tmp_path / "killed"
    proc = subprocess.Popen(
        convert_cli([lift_demos], root),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the kill takes datatrove's manager with it
    )
    parts = root / STAGING_DIR / "parts"
    deadline = time.time() + 300
    while not list(parts.glob("*/index_part_done.json")) and time.time() < deadline:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(list(parts.glob("*/index_part_done.json"))) == 1  # killed with the second episode in flight
    assert not (root / "meta" / "info.json").exists()
    result = convert([lift_demos], options(root, resume=True))
    assert result.exit_code == EXIT_OK
    assert_same_dataset(root, converted.root)


@pytest.mark.slow
def test_ctrl_c_leaves_a_loadable_dataset_and_resume_completes_it(
    lift_demos, converted, tmp_path, monkeypatch
):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    real = episode_job.convert_episode
    calls = []

    def interrupt_second(job, on_frame=None):
        calls.append(job)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(job, on_frame)

    monkeypatch.setattr(episode_job, "convert_episode", interrupt_second)
    root = tmp_path / "interrupted"
    result = convert([lift_demos], options(root))
    assert result.exit_code == EXIT_INTERRUPTED and result.report["status"] == "interrupted"
    assert LeRobotDataset("local/lift", root=root, video_backend="pyav").meta.total_episodes == 1
    monkeypatch.setattr(episode_job, "convert_episode", real)
    resumed = convert([lift_demos], options(root, resume=True))
    assert resumed.exit_code == EXIT_OK and resumed.report["status"] == "complete"
    assert_same_dataset(root, converted.root)


@pytest.mark.slow
def test_two_workers_write_the_same_dataset_as_one(lift_demos, converted, tmp_path):
    result = convert([lift_demos], options(tmp_path / "two", workers=2))
    assert result.exit_code == EXIT_OK
    assert_same_dataset(result.root, converted.root)


def test_resume_with_other_options_is_refused(lift_demos, tmp_path, monkeypatch):
    def stop(job, on_frame=None):
        raise KeyboardInterrupt

    monkeypatch.setattr(episode_job, "convert_episode", stop)
    root = tmp_path / "other"
    assert convert([lift_demos], options(root, cameras={"global": "agentview"})).exit_code == EXIT_INTERRUPTED
    with pytest.raises(ValueError, match="differ"):
        convert([lift_demos], options(root, resume=True))
