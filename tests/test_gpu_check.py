"""benchmarks/gpu_check.py in its CPU smoke mode (`--size tiny --device cpu`, the miniature tokenizer): every
field of the JSON is written, and an out-of-memory batch is recorded (and retried with gradient
checkpointing where the backbone has the switch) instead of ending the run."""

import importlib.util
import json
from pathlib import Path

import lerobot
import pytest
import torch

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "gpu_check.py"
TOP_LEVEL = {
    *("status", "gpu", "gpu_memory_gib", "cpu", "device", "torch", "cuda", "lerobot", "transformers"),
    *("peft", "python", "commit", "pi05_size", "weights", "budget_s", "warmup", "torch_threads"),
    *("train_step", "latency_batch1", "notes", "config", "language", "language_note", "elapsed_s"),
    *("build_s", "params", "memory_after_build_mib"),
}
TIMING = {"median_s", "p10_s", "p90_s", "n"}
OOM_BATCH = 4


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    spec = importlib.util.spec_from_file_location("gpu_check", SCRIPT)
    gpu_check = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gpu_check)
    real = gpu_check.train_steps

    def train_steps(policy, optimizer, batch, args, device):
        checkpointing = getattr(policy.model.backbone, "gradient_checkpointing", False)
        if batch["action"].shape[0] == OOM_BATCH and not checkpointing:
            raise torch.OutOfMemoryError("CUDA out of memory. Tried to allocate 20.00 GiB (simulated)")
        return real(policy, optimizer, batch, args, device)

    gpu_check.train_steps = train_steps
    out = tmp_path_factory.mktemp("gpu_check") / "gpu_check.json"
    argv = ["--size", "tiny", "--device", "cpu", "--batch-sizes", f"2,{OOM_BATCH}", "--out", str(out)]
    gpu_check.main([*argv, "--warmup", "1", "--train-steps", "2", "--latency-repeats", "2"])
    return json.loads(out.read_text()), gpu_check


def test_smoke_run_writes_every_field(smoke):
    report, gpu_check = smoke
    assert report.keys() >= TOP_LEVEL
    assert report["status"] == "complete" and report["device"] == "cpu" and report["gpu"] is None
    assert report["lerobot"] == lerobot.__version__ and report["commit"]
    assert report["language"] == "tokenizer"  # the miniature tokenizer, through the real preprocessor
    config = report["config"]
    assert (config["pi05_size"], config["vla_dtype"], config["lora_rank"], config["lora_alpha"]) == (
        "tiny",
        "bfloat16",
        16,
        32,
    )
    assert report["params"]["lora"] > 0 and report["params"]["bfloat16"] > 0
    assert set(report["train_step"]) == set(gpu_check.PHASES)
    for phase in report["train_step"].values():
        assert TIMING | {"peak_memory_mib", "loss_finite", "batch_size"} <= phase["batch_2"].keys()
        assert phase["batch_2"]["loss_finite"] and phase["batch_2"]["median_s"] > 0
        assert phase["batch_2"]["peak_memory_mib"] > 0  # the CPU's peak RSS
        assert phase["trainable_params"] > 0
    frozen, unfrozen = (report["train_step"][p]["trainable_params"] for p in gpu_check.PHASES[:2])
    assert frozen < unfrozen  # the VLM joins at freeze_backbone_steps
    for name, steps in (("ddpm100", 100), ("ddim10", 10)):
        latency = report["latency_batch1"][name]
        assert TIMING | {"noise_scheduler", "within_budget", "peak_memory_mib"} <= latency.keys()
        assert latency["num_inference_steps"] == steps and latency["chunk_shape"] == [1, 8, 12]
        assert latency["chunk_finite"]


def test_out_of_memory_is_recorded_and_retried_with_checkpointing(smoke):
    report, _ = smoke
    for phase in report["train_step"].values():
        assert phase[f"batch_{OOM_BATCH}"]["error"] == "out of memory"
        assert "simulated" in phase[f"batch_{OOM_BATCH}"]["message"]
        retry = phase.get(f"batch_{OOM_BATCH}_gradient_checkpointing")
        if retry is not None:  # the backbone has a gradient-checkpointing switch
            assert retry.keys() >= TIMING and retry["loss_finite"]


def test_the_cpu_peak_is_reset_between_measurements(smoke):
    """A measurement's CPU peak is its own: memory freed before the reset does not count."""
    import numpy as np

    _, gpu_check = smoke
    cpu = torch.device("cpu")
    block = np.ones(300 * 2**20 // 8)  # 300 MiB, touched
    with_block = gpu_check.peak_mib(cpu)
    del block
    gpu_check.reset_peak(cpu)
    assert gpu_check.peak_mib(cpu) < with_block - 250
