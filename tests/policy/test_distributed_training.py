"""Training on LeRobot's own distributed path (torchrun + accelerate, gloo on CPU), and `--resume=true`.

Two processes train Stage 1 through the backbone's thaw, then Stage 2 from that checkpoint: every replica
must hold the same weights after the last update (the thawed encoder included, which DDP only
synchronises when it was trainable from the start), and the checkpoint loads and acts like one written
by a single process. An interrupted run resumed from its checkpoint ends with exactly the weights of the
run that was never interrupted: the stage, the freeze schedule and the step count continue."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from lerobot_index.modeling_index import IndexPolicy
from tests.policy.factories import SMALL, observation

BIN = Path(sys.executable).parent
HARNESS = Path(__file__).with_name("record_rank_weights.py")
ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1", "TOKENIZERS_PARALLELISM": "false"}
SMALL_FLAGS = [
    "--policy.dim_model=32",
    "--policy.expert_ff_dim=64",
    "--policy.expert_layers=1",
    "--policy.vision_channels=[8,16]",
    "--policy.spatial_keypoints=8",
    f"--policy.image_size={SMALL['image_size']}",
    "--policy.decoder_down_dims=[16,32]",
    "--policy.decoder_step_embed_dim=16",
    "--policy.num_inference_steps=5",
]

pytestmark = pytest.mark.slow


def _run(command: list, env: dict | None = None) -> str:
    run = subprocess.run(
        [str(c) for c in command], capture_output=True, text=True, timeout=900, env=env or ENV
    )
    assert run.returncode == 0, (run.stdout + run.stderr)[-5000:]
    return run.stdout + run.stderr


def _flags(dataset, output: Path, *extra: str) -> list[str]:
    return [
        f"--dataset.repo_id={dataset.repo_id}",
        f"--dataset.root={dataset.root}",
        "--dataset.video_backend=pyav",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--num_workers=0",
        "--log_freq=1",
        "--save_freq=2",
        "--seed=3",
        "--trackio.enable=false",
        f"--output_dir={output}",
        *extra,
    ]


def _torchrun(dataset, output: Path, last_step: int, *extra: str) -> str:
    """lerobot-train on 2 CPU processes, each replica's final weights recorded under `output`.ranks/."""
    env = {**ENV, "INDEX_RANK_WEIGHTS": f"{output}.ranks", "INDEX_LAST_STEP": str(last_step)}
    command = [BIN / "torchrun", "--standalone", "--nproc-per-node=2", HARNESS]
    flags = _flags(dataset, output, "--accelerator.init_process_group.backend=gloo", *extra)
    return _run(command + flags, env)


def _weights(path: Path) -> dict[str, torch.Tensor]:
    return load_file(str(path / "model.safetensors" if path.is_dir() else path))


def _assert_equal_weights(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    different = [k for k in a if not torch.equal(a[k], b[k])]
    assert not different, f"{len(different)} tensors differ, e.g. {different[:3]}"


def _checkpoint(output: Path, step: int) -> Path:
    return output / "checkpoints" / f"{step:06d}" / "pretrained_model"


def _act(checkpoint: Path) -> torch.Tensor:
    policy = IndexPolicy.from_pretrained(checkpoint).eval()
    torch.manual_seed(0)
    return policy.predict_action_chunk(observation())


@pytest.fixture(scope="module")
def two_process_runs(policy_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("ddp")
    stage1 = out / "stage1"
    log1 = _torchrun(
        policy_dataset, stage1, 4, "--policy.type=index", "--policy.freeze_backbone_steps=2", "--steps=4",
        "--batch_size=2", *SMALL_FLAGS,
    )  # fmt: skip
    stage2 = out / "stage2"
    log2 = _torchrun(
        policy_dataset, stage2, 2, f"--policy.path={_checkpoint(stage1, 4)}", "--policy.stage=2",
        "--steps=2", "--batch_size=2",
    )  # fmt: skip
    return out, log1, log2


def test_every_replica_holds_the_same_weights_through_the_thaw_and_stage_2(two_process_runs):
    out, log1, log2 = two_process_runs
    assert re.search(r"step:1 .*loss_hand:.*train_step:0\.000", log2), log2[-3000:]  # Stage 2 counts afresh
    for stage, last in (("stage1", 4), ("stage2", 2)):
        ranks = Path(f"{out / stage}.ranks")
        rank0, rank1 = _weights(ranks / "rank0.safetensors"), _weights(ranks / "rank1.safetensors")
        _assert_equal_weights(rank0, rank1)
        _assert_equal_weights(rank0, _weights(_checkpoint(out / stage, last)))
        assert int(rank0["train_step"]) == last  # one count per update, not per process
    # The encoder was frozen for updates 1-2 and trained in 3-4, on both processes alike.
    assert re.search(r"step:2 .*backbone_frozen:1\.000", log1) and re.search(
        r"step:3 .*backbone_frozen:0\.000", log1
    )
    policy = IndexPolicy.from_pretrained(_checkpoint(out / "stage1", 4))
    encoder = {n for n, p in policy.named_parameters() if id(p) in map(id, policy.model.encoder_parameters())}
    at2, at4 = _weights(_checkpoint(out / "stage1", 2)), _weights(_checkpoint(out / "stage1", 4))
    assert any(not torch.equal(at2[n], at4[n]) for n in encoder)


def test_a_two_process_checkpoint_loads_and_acts_like_a_single_process_one(
    two_process_runs, policy_dataset, tmp_path
):
    out, _, _ = two_process_runs
    single = tmp_path / "single"
    _run([
        BIN / "lerobot-train",
        *_flags(policy_dataset, single, f"--policy.path={_checkpoint(out / 'stage1', 4)}", "--policy.stage=2",
                "--steps=2", "--batch_size=4"),
    ])  # fmt: skip
    distributed, one = _checkpoint(out / "stage2", 2), _checkpoint(single, 2)
    a, b = _weights(distributed), _weights(one)
    assert {k: (v.shape, v.dtype) for k, v in a.items()} == {k: (v.shape, v.dtype) for k, v in b.items()}
    config_a, config_b = (json.loads((p / "config.json").read_text()) for p in (distributed, one))
    assert config_a == config_b
    assert sorted(p.name for p in distributed.iterdir()) == sorted(p.name for p in one.iterdir())
    actions, reference = _act(distributed), _act(one)
    assert actions.shape == reference.shape and torch.isfinite(actions).all()
    # Both runs made the same two updates from the same Stage-1 weights.
    stage1 = _weights(_checkpoint(out / "stage1", 4))
    moved_a = {k for k in a if a[k].dtype.is_floating_point and not torch.equal(a[k], stage1[k])}
    moved_b = {k for k in b if b[k].dtype.is_floating_point and not torch.equal(b[k], stage1[k])}
    assert moved_a == moved_b and moved_a


def test_an_interrupted_run_resumes_exactly(policy_dataset, tmp_path):
    whole = tmp_path / "whole"
    flags = [
        "--policy.type=index",
        "--policy.freeze_backbone_steps=2",
        "--steps=4",
        "--batch_size=4",
        *SMALL_FLAGS,
    ]
    log = _run([BIN / "lerobot-train", *_flags(policy_dataset, whole, *flags)])
    assert re.search(r"step:2 .*backbone_frozen:1\.000", log) and re.search(
        r"step:3 .*backbone_frozen:0\.000", log
    )

    # The same run cut off after its step-2 checkpoint: nothing later was written.
    cut = tmp_path / "cut"
    shutil.copytree(whole, cut, symlinks=True)
    shutil.rmtree(cut / "checkpoints" / "000004")
    (cut / "checkpoints" / "last").unlink()
    (cut / "checkpoints" / "last").symlink_to("000002")
    config = _checkpoint(cut, 2) / "train_config.json"
    resumed = _run([BIN / "lerobot-train", f"--config_path={config}", "--resume=true", f"--output_dir={cut}"])
    # The step buffer and the freeze continue where the checkpoint left them: the first resumed update is
    # the 3rd, with the encoder thawed.
    assert re.search(r"step:3 .*train_step:2\.000 .*backbone_frozen:0\.000", resumed), resumed[-3000:]
    assert not re.search(r"step:[12] ", resumed)
    _assert_equal_weights(_weights(_checkpoint(whole, 4)), _weights(_checkpoint(cut, 4)))
