"""The env and eval paths end to end, with a trivially constructed LeRobot policy (untrained ACT)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy
from tests.helpers import make_act_checkpoint

LEROBOT_EVAL = Path(sys.executable).with_name("lerobot-eval")


@pytest.fixture(scope="module")
def act_checkpoint(tmp_path_factory):
    return make_act_checkpoint(tmp_path_factory.mktemp("act") / "pretrained_model")


@pytest.mark.slow
@pytest.mark.parametrize("n_envs", [1, 2], ids=["sync", "async"])
def test_lerobot_eval_runs_robosuite_dex_with_no_extra_flags(act_checkpoint, tmp_path, n_envs):
    cmd = [
        str(LEROBOT_EVAL),
        f"--policy.path={act_checkpoint}",
        "--env.type=robosuite_dex",
        "--env.task=Stack",
        "--env.image_size=64",
        "--env.episode_length=4",
        f"--eval.n_episodes={n_envs}",
        f"--eval.batch_size={n_envs}",
        f"--eval.use_async_envs={'true' if n_envs > 1 else 'false'}",
        "--policy.device=cpu",
        f"--output_dir={tmp_path / 'eval'}",
    ]
    run = subprocess.run(
        cmd, capture_output=True, text=True, timeout=600, env={**os.environ, "HF_HUB_OFFLINE": "1"}
    )
    assert run.returncode == 0, run.stderr[-3000:]
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert len(info["per_task"][0]["metrics"]["successes"]) == n_envs


@pytest.mark.slow
def test_index_eval_writes_per_episode_funnel_records_and_videos(act_checkpoint, tmp_path):
    summary = evaluate_policy(
        EvalSettings(
            act_checkpoint, tmp_path, tasks=["Lift"], n_episodes=2, seed=5, max_videos=1, episode_length=5
        )
    )
    episodes = json.loads((tmp_path / "episodes.json").read_text())
    assert [e["seed"] for e in episodes] == [5, 6]
    assert all(len(e["steps"]) == 5 for e in episodes)
    assert {"reach_distance", "contacts", "eef_pos", "grasp"} <= set(episodes[0]["steps"][0])
    assert summary["per_task"]["Lift"]["counts"]["episodes"] == 2
    assert (tmp_path / episodes[0]["video"]).stat().st_size > 1000 and "video" not in episodes[1]
    assert json.loads((tmp_path / "funnel.json").read_text())["pooled"]["counts"]["episodes"] == 2


@pytest.mark.slow
def test_index_eval_command_loads_a_lerobot_act_checkpoint_in_a_fresh_process(act_checkpoint, tmp_path):
    # a fresh process has registered no LeRobot policy type until something imports them
    cmd = [str(LEROBOT_EVAL.with_name("lerobot-index")), "eval", "--policy-path", str(act_checkpoint)]
    cmd += ["--output-dir", str(tmp_path), "--n-episodes", "1", "--episode-length", "2", "--max-videos", "0"]
    run = subprocess.run(
        cmd, capture_output=True, text=True, timeout=600, env={**os.environ, "HF_HUB_OFFLINE": "1"}
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert json.loads((tmp_path / "funnel.json").read_text())["policy_type"] == "act"
