"""lerobot-train (Stage 1 -> resume -> Stage 2) on a dataset the test builds, then lerobot-eval and
`lerobot-index eval` on robosuite_dex: the commands a user runs, with no extra flags for the plugin."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"}


def _run(*args: str) -> str:
    run = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=900, env=ENV)
    assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
    return run.stdout + run.stderr


def _train(dataset, output: Path, *flags: str) -> str:
    return _run(
        BIN / "lerobot-train",
        f"--dataset.repo_id={dataset.repo_id}",
        f"--dataset.root={dataset.root}",
        "--dataset.video_backend=pyav",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--batch_size=4",
        "--save_freq=2",
        "--log_freq=1",
        "--num_workers=0",
        f"--output_dir={output}",
        *flags,
    )


@pytest.fixture(scope="module")
def stage2_checkpoint(policy_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("e2e")
    _train(policy_dataset, out / "stage1", "--policy.type=index", "--steps=4")
    resumed = _run(
        BIN / "lerobot-train",
        f"--config_path={out / 'stage1/checkpoints/last/pretrained_model/train_config.json'}",
        "--resume=true",
        "--steps=6",
    )
    # The step buffer came back from the checkpoint: the first resumed step is the 5th.
    assert re.search(r"step:5 .*train_step:4\.000", resumed), resumed[-3000:]
    log = _train(
        policy_dataset,
        out / "stage2",
        f"--policy.path={out / 'stage1/checkpoints/last/pretrained_model'}",
        "--policy.stage=2",
        "--policy.num_inference_steps=10",
        "--steps=2",
    )
    assert re.search(r"step:1 .*lr:1\.0e-04 .*loss_hand:.*train_step:0\.000", log), log[-3000:]
    groups = json.loads(
        (out / "stage2/checkpoints/last/training_state/optimizer_param_groups.json").read_text()
    )
    assert {g["name"]: g["lr"] for g in groups} == {
        "hand_decoder": 1e-4,
        "stage1_head": 1e-6,
        "backbone": 1e-6,
    }
    return out / "stage2/checkpoints/last/pretrained_model"


@pytest.mark.slow
def test_lerobot_eval_runs_a_trained_index_checkpoint_on_robosuite_dex(stage2_checkpoint, tmp_path):
    _run(
        BIN / "lerobot-eval",
        f"--policy.path={stage2_checkpoint}",
        "--env.type=robosuite_dex",
        "--env.task=Lift",
        "--env.image_size=32",  # the size the policy was trained on (another is refused)
        "--env.episode_length=8",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        "--eval.use_async_envs=false",
        "--policy.device=cpu",
        f"--output_dir={tmp_path}",
    )
    info = json.loads((tmp_path / "eval_info.json").read_text())
    assert len(info["per_task"][0]["metrics"]["successes"]) == 1


@pytest.mark.slow
def test_index_eval_records_the_policys_gamma_chunks(stage2_checkpoint, tmp_path):
    _run(
        BIN / "lerobot-index",
        "eval",
        "--policy-path",
        stage2_checkpoint,
        "--output-dir",
        tmp_path,
        "--n-episodes",
        "1",
        "--episode-length",
        "8",
        "--max-videos",
        "0",
        "--device",
        "cpu",
    )
    (episode,) = json.loads((tmp_path / "episodes.json").read_text())
    assert [c["step"] for c in episode["gamma_chunks"]] == [0, 6]  # one γ̂ chunk per query of 6 actions
    assert all(len(c["gamma_hat"]) == 8 for c in episode["gamma_chunks"])
