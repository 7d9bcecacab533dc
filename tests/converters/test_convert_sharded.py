"""Sharded conversion on datatrove: local tasks and Slurm jobs write the dataset one process writes, with
one γ calibration and one problems report over all shards; a killed task reruns alone."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from lerobot_index.converters import sharded
from lerobot_index.converters.convert import EXIT_INTERRUPTED, EXIT_SKIPPED, STAGING_DIR, convert

from lerobot_index.errors import UserError
from lerobot_index.intent.calibration import IntentCalibration
from tests.converters import slurm_standin
from tests.converters.conftest import add_unloadable_demo, convert_cli, options

STATE_ONLY = {"cameras": {}, "camera_fovy": {}, "environment_state": "object"}
REPORT_KEYS = ("status", "inputs", "options", "fps", "hand", "converted", "skipped", "frames")


@pytest.fixture(scope="module")
def inputs(lift_demos, tmp_path_factory) -> list:
    """Two good demos and one that passes the checks but cannot be loaded by MuJoCo (it fails in the shard
    that writes it; its hand closes fully, which would move γ's bounds if it were calibrated on), and a
    file that is not HDF5 (found when planning)."""
    tmp = tmp_path_factory.mktemp("sharded_inputs")
    mixed = tmp / "mixed.hdf5"
    shutil.copy(lift_demos, mixed)
    add_unloadable_demo(mixed)
    not_hdf5 = tmp / "notes.hdf5"
    not_hdf5.write_text("these are not demonstrations\n")
    return [mixed, not_hdf5]


@pytest.fixture(scope="module")
def one_process(inputs, tmp_path_factory):
    return convert(inputs, options(tmp_path_factory.mktemp("one") / "ds", **STATE_ONLY))


def assert_same_conversion(a, b) -> None:
    """Rows, stats, γ calibration, conversion report and verification of two conversions."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    tables = [
        LeRobotDataset("local/lift", root=r.root, video_backend="pyav").hf_dataset.with_format("numpy")
        for r in (a, b)
    ]
    assert tables[0].column_names == tables[1].column_names
    for key in tables[0].column_names:
        np.testing.assert_array_equal(np.stack(tables[0][key]), np.stack(tables[1][key]), err_msg=key)
    stats = [json.loads((r.root / "meta/stats.json").read_text()) for r in (a, b)]
    assert stats[0] == stats[1]
    assert IntentCalibration.load(a.root).to_dict() == IntentCalibration.load(b.root).to_dict()
    for key in REPORT_KEYS:
        assert a.report[key] == b.report[key], key
    assert a.report["verification"] == b.report["verification"]
    assert (a.exit_code, a.episodes, a.frames) == (b.exit_code, b.episodes, b.frames)


def test_the_one_process_reference_skips_the_broken_episode_and_file(one_process, inputs):
    assert one_process.exit_code == EXIT_SKIPPED and one_process.episodes == 2
    skipped = sorted((p.file, p.episode or "") for p in one_process.skipped)
    assert skipped == [(str(inputs[0]), "demo_3"), (str(inputs[1]), "")]


@pytest.mark.slow
def test_two_local_tasks_write_what_one_process_writes(inputs, one_process, tmp_path):
    """Task 0 writes episodes 0 and 2 (the broken one), task 1 episode 1, in two processes."""
    sharded = convert(inputs, options(tmp_path / "ds", tasks=2, workers=2, **STATE_ONLY))
    assert_same_conversion(sharded, one_process)
    assert not (sharded.root / STAGING_DIR).exists()


@pytest.mark.slow
def test_a_killed_task_reruns_alone_and_the_result_is_identical(inputs, one_process, tmp_path):
    root = tmp_path / "ds"
    proc = subprocess.Popen(
        convert_cli(inputs, root, "--cameras", "none", "--environment-state", "object", "--tasks", "2"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the kill takes datatrove's manager with it
    )
    staging = root / STAGING_DIR
    deadline = time.time() + 300
    while not list(staging.glob("datatrove/*/2_tasks/convert/completions/00000")):
        assert time.time() < deadline and proc.poll() is None, "task 0 never completed"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # task 1 (episode 1) in flight
    proc.wait()
    assert not (root / "meta" / "info.json").exists()
    task_0 = {p: p.stat().st_mtime_ns for p in staging.glob("parts/episode_00000[02]*")}
    assert len(task_0) == 2  # episode 0's part and episode 2's failure record
    resumed = convert(inputs, options(root, resume=True, tasks=2, **STATE_ONLY))
    assert_same_conversion(resumed, one_process)
    assert resumed.report["converted"] == one_process.report["converted"]


def test_a_failed_local_task_is_named_by_its_log_and_resume_converts_only_its_share(
    inputs, one_process, tmp_path, monkeypatch
):
    """Task 1 of 2 fails outside any one episode (as a lost disk or an out-of-memory kill would): the run
    finishes what task 0 wrote, names task 1's log, and `--resume` converts task 1's episode alone."""
    real = sharded.convert_jobs
    converted = []

    def fail_task_1(jobs, staging):
        indices = [job["episode"]["index"] for job in jobs]
        if 1 in indices:
            raise OSError("disk gone")
        converted.extend(indices)
        return real(jobs, staging)

    monkeypatch.setattr(sharded, "convert_jobs", fail_task_1)
    root = tmp_path / "ds"
    failed = convert(inputs, options(root, tasks=2, **STATE_ONLY))
    assert failed.exit_code == EXIT_INTERRUPTED and failed.episodes == 1
    (log,) = [line.strip("- ").strip() for line in failed.summary.splitlines() if line.endswith(".log")]
    assert log.endswith("task_00001.log") and "disk gone" in Path(log).read_text()
    monkeypatch.setattr(
        sharded,
        "convert_jobs",
        lambda jobs, staging: converted.extend(j["episode"]["index"] for j in jobs) or real(jobs, staging),
    )
    resumed = convert(inputs, options(root, resume=True, tasks=2, **STATE_ONLY))
    assert converted == [0, 2, 1]  # task 0's episodes once, then task 1's
    assert_same_conversion(resumed, one_process)


def _standin_slurm(tmp_path, monkeypatch):
    state = tmp_path / "slurm"
    slurm_standin.install(tmp_path / "bin", state)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}{os.pathsep}{os.environ['PATH']}")
    return state


@pytest.mark.slow
def test_slurm_chains_shards_into_the_merge_and_a_killed_task_reruns_alone(
    inputs, one_process, tmp_path, monkeypatch
):
    """datatrove's Slurm executor, its job scripts run by a stand-in sbatch: a 2-task array for the shards
    whose task 1 Slurm kills, a merge job chained with afterok that therefore never starts; `--resume`
    submits task 1 alone and the merge, and the result equals the one-process conversion."""
    state = _standin_slurm(tmp_path, monkeypatch)
    monkeypatch.setenv(slurm_standin.KILL_TASK, "1")
    slurm = {"executor": "slurm", "slurm_partition": "cpu", "tasks": 2, **STATE_ONLY}
    submitted = convert(inputs, options(tmp_path / "ds", **slurm))
    assert submitted.report["status"] == "submitted" and "--resume" in submitted.summary
    shards, merge = slurm_standin.jobs(state)
    assert shards["tasks"] == 2 and shards["codes"][0] == 0 and shards["codes"][1] == 137
    assert merge["dependency"] == f"afterok:{shards['id']}" and not merge["ran"]
    assert not (tmp_path / "ds" / "meta" / "info.json").exists()

    monkeypatch.delenv(slurm_standin.KILL_TASK)
    convert(inputs, options(tmp_path / "ds", resume=True, **slurm))
    rerun, merged = slurm_standin.jobs(state)[2:]
    assert rerun["tasks"] == 1 and rerun["succeeded"]
    assert merged["dependency"] == f"afterok:{rerun['id']}" and merged["succeeded"]
    done = convert(inputs, options(tmp_path / "ds", resume=True, **STATE_ONLY))
    assert_same_conversion(done, one_process)
    assert (tmp_path / "ds.logs").is_dir()  # the jobs' logs are kept beside the dataset


def test_slurm_without_a_partition_or_sbatch_is_refused_before_anything_is_read(tmp_path, monkeypatch):
    with pytest.raises(UserError, match="partition"):
        options(tmp_path / "ds", executor="slurm")
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(UserError, match="sbatch"):
        options(tmp_path / "ds", executor="slurm", slurm_partition="cpu")
    assert not (tmp_path / "ds").exists()


def test_an_unknown_executor_is_refused(tmp_path):
    with pytest.raises(UserError, match="executor"):
        options(tmp_path / "ds", executor="ray")
