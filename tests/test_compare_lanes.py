"""benchmarks/compare_lanes.sh, the lanes a long comparison runs in: every queued line runs exactly once over
several lanes, and a line whose lane was killed midway is taken up by the next lane started, not lost."""

import os
import signal
import subprocess
import time
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "compare_lanes.sh"


def _fake_compare(tmp_path, seconds):
    """A stand-in for `lerobot-index compare`: appends its `--runs` value to a log after `seconds`."""
    fake = tmp_path / "fake-lerobot-index"
    log = tmp_path / "ran.txt"
    fake.write_text(f'#!/usr/bin/env bash\nsleep {seconds}\necho "${{@: -1}}" >> {log}\n')
    fake.chmod(0o755)
    return fake, log


def _lane(tmp_path, fake, queue, **popen):
    """One lane of compare_lanes.sh on `queue`, comparing with `fake`."""
    output_dir, results_dir = tmp_path / "out", tmp_path / "store"
    command = ["bash", str(SCRIPT), "compare_tiny", str(output_dir), str(results_dir), str(queue)]
    return subprocess.Popen(command, env={**os.environ, "LEROBOT_INDEX": str(fake)}, **popen)


def test_two_lanes_run_every_queued_line_once(tmp_path):
    fake, log = _fake_compare(tmp_path, 0.2)
    queue = tmp_path / "queue.txt"
    lines = ["index_full,index_full_ddim3", "act", "act_seed1", "diffusion", "index_native"]
    queue.write_text("\n".join(lines) + "\n")
    lanes = [_lane(tmp_path, fake, queue) for _ in range(2)]
    for lane in lanes:
        assert lane.wait(timeout=60) == 0
    assert sorted(log.read_text().split()) == sorted(lines)
    assert all((tmp_path / "out" / "lanes" / f"{line}.done").exists() for line in lines)


def test_the_line_of_a_killed_lane_is_run_by_the_next_lane(tmp_path):
    fake, log = _fake_compare(tmp_path, 30)
    queue = tmp_path / "queue.txt"
    queue.write_text("act\n")
    lane = _lane(tmp_path, fake, queue, start_new_session=True)
    claim = tmp_path / "out" / "lanes" / "act.claim"
    for _ in range(100):
        if claim.exists():
            break
        time.sleep(0.1)
    os.killpg(lane.pid, signal.SIGKILL)  # a job's time limit: the lane and its comparison, midway
    lane.wait()
    assert not log.exists()
    fast, _ = _fake_compare(tmp_path, 0)
    assert _lane(tmp_path, fast, queue).wait(timeout=60) == 0
    assert log.read_text().split() == ["act"]


def test_the_state_comparison_s_queue_holds_every_run_once_with_the_runs_that_read_its_checkpoint():
    from lerobot_index.analysis.compare import CompareConfig

    queue = SCRIPT.parent / "compare_state_queue.txt"
    lines = [line.split(",") for line in queue.read_text().split()]
    runs = CompareConfig.load("compare_state").runs
    queued = [name for line in lines for name in line]
    assert sorted(queued) == sorted(runs)
    line_of = {name: i for i, line in enumerate(lines) for name in line}
    for name, run in runs.items():
        source = run.eval_of or run.stage1_from
        if source:
            assert line_of[name] == line_of[source], f"{name} must share a lane with {source}"
