"""benchmarks/gpu_check.py in its CPU smoke mode (`--size tiny --device cpu`, miniature assets), for π0.5 and
SmolVLA: every field of the JSON is written; the unfrozen Stage 1 is measured with gradient checkpointing off
and on, and the entries say which really ran checkpointed; an out-of-memory batch is recorded and retried
with checkpointing instead of ending the run. At full size only the prompt path is run (no model is built):
the real preprocessor with the stand-in tokenizers, when the real ones cannot be loaded offline."""

import importlib.util
import json
from pathlib import Path

import lerobot
import pytest
import torch

import lerobot_index.policy.backbones.vla as vla
from lerobot_index.policy.backbones import miniature, standins

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "gpu_check.py"
TOP_LEVEL = {
    *("status", "gpu", "gpu_memory_gib", "cpu", "device", "torch", "cuda", "lerobot", "transformers"),
    *("peft", "python", "commit", "backbone", "size", "weights", "budget_s", "warmup", "torch_threads"),
    *("train_step", "latency_batch1", "notes", "config", "language", "language_note", "elapsed_s"),
    *("build_s", "params", "memory_after_build_mib", "tokenizer", "prompt"),
}
TIMING = {"median_s", "p10_s", "p90_s", "n"}
OOM_BATCH = 4


def load_gpu_check():
    spec = importlib.util.spec_from_file_location("gpu_check", SCRIPT)
    gpu_check = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gpu_check)
    return gpu_check


@pytest.fixture(scope="module", params=["pi05", "smolvla"])
def smoke(request, tmp_path_factory):
    """(report, gpu_check module, [(batch size, checkpointing flag, checkpoint calls) per measurement])."""
    gpu_check = load_gpu_check()
    real, calls, steps = gpu_check.train_steps, [0], []

    def counted_checkpoint(*args, **kwargs):
        calls[0] += 1
        return real_checkpoint(*args, **kwargs)

    def train_steps(policy, optimizer, batch, args, device):
        checkpointing = policy.model.backbone.gradient_checkpointing
        if batch["action"].shape[0] == OOM_BATCH and not checkpointing:
            raise torch.OutOfMemoryError("CUDA out of memory. Tried to allocate 20.00 GiB (simulated)")
        calls[0] = 0
        result = real(policy, optimizer, batch, args, device)
        steps.append((batch["action"].shape[0], checkpointing, calls[0]))
        return result

    real_checkpoint = vla.checkpoint
    gpu_check.train_steps = train_steps
    vla.checkpoint = counted_checkpoint
    out = tmp_path_factory.mktemp("gpu_check") / "gpu_check.json"
    argv = [
        "--size",
        "tiny",
        "--device",
        "cpu",
        "--backbone",
        request.param,
        "--batch-sizes",
        f"2,{OOM_BATCH}",
    ]
    try:
        gpu_check.main(
            [*argv, "--out", str(out), "--warmup", "1", "--train-steps", "2", "--latency-repeats", "2"]
        )
    finally:
        vla.checkpoint = real_checkpoint
    return json.loads(out.read_text()), gpu_check, steps


def test_smoke_run_writes_every_field(smoke):
    report, gpu_check, _ = smoke
    assert report.keys() >= TOP_LEVEL
    assert report["status"] == "complete" and report["device"] == "cpu" and report["gpu"] is None
    assert report["lerobot"] == lerobot.__version__ and report["commit"]
    assert report["language"] == "tokenizer"  # the miniature tokenizer, through the real preprocessor
    assert report["tokenizer"]["kind"] == "miniature" and report["tokenizer"]["vocab_size"] > 256
    assert report["prompt"]["ids_in_table"] and report["prompt"]["valid_tokens"] >= 4
    assert (
        report["prompt"]["max_id"] < report["tokenizer"]["vocab_size"] <= report["prompt"]["embedding_rows"]
    )
    config = report["config"]
    assert (config["backbone"], config["vla_dtype"], config["lora_rank"], config["lora_alpha"]) == (
        report["backbone"],
        "bfloat16",
        16,
        32,
    )
    if report["backbone"] == "pi05":
        assert config["pi05_size"] == "tiny" and "vlm" not in report
    else:
        assert report["vlm"]["kind"] == "miniature" and config["vlm_model_name"] == report["vlm"]["name"]
        assert config["smolvla_vlm_layers"] == miniature.TINY_SMOLVLM["text"]["num_hidden_layers"]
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


def test_unfrozen_stage1_is_measured_with_checkpointing_off_and_on(smoke):
    report, _, _ = smoke
    phases = report["train_step"]
    off, on = (
        phases["stage1_vlm_unfrozen"]["batch_2"],
        phases["stage1_vlm_unfrozen"]["batch_2_gradient_checkpointing"],
    )
    assert (off["gradient_checkpointing"], on["gradient_checkpointing"]) == (False, True)
    for entry in (off, on):
        assert (
            entry.keys() >= TIMING | {"peak_memory_mib"} and entry["loss_finite"] and "oom_retry" not in entry
        )
    for phase in ("stage1_vlm_frozen", "stage2"):  # measured once, as --gradient-checkpointing says (off)
        assert phases[phase]["batch_2"]["gradient_checkpointing"] is False
        assert "batch_2_gradient_checkpointing" not in phases[phase]


def test_checkpointed_entries_ran_checkpointed(smoke):
    """The switch is real: measurements recorded with checkpointing on went through torch's checkpoint,
    the others never did (one unfrozen entry of each, at batch 2)."""
    _, _, steps = smoke
    assert {on for _, on, _ in steps} == {False, True}
    for _, on, calls in steps:
        assert (calls > 0) == on, steps
    assert sum(1 for batch, on, _ in steps if batch == 2 and on) == 1


def test_out_of_memory_is_recorded_and_retried_with_checkpointing(smoke):
    report, _, _ = smoke
    for name, phase in report["train_step"].items():
        assert phase[f"batch_{OOM_BATCH}"]["error"] == "out of memory"
        assert "simulated" in phase[f"batch_{OOM_BATCH}"]["message"]
        retry = phase[f"batch_{OOM_BATCH}_gradient_checkpointing"]
        assert retry.keys() >= TIMING and retry["loss_finite"] and retry["gradient_checkpointing"]
        # The unfrozen phase measures checkpointing anyway; elsewhere it is the out-of-memory retry.
        assert retry.get("oom_retry", False) == (name != "stage1_vlm_unfrozen")


def _saved_activation_bytes(policy) -> int:
    """Bytes autograd keeps for the backward pass of one Stage-1 loss (what checkpointing trades away)."""
    from tests.policy.factories import language, training_batch

    saved = []

    def pack(tensor):
        saved.append(tensor.numel() * tensor.element_size())
        return tensor

    torch.manual_seed(5)
    with torch.autograd.graph.saved_tensors_hooks(pack, lambda tensor: tensor):
        policy(language(training_batch()))
    return sum(saved)


@pytest.mark.parametrize("backbone", ["pi05", "smolvla"])
def test_set_checkpointing_switches_a_built_policy(backbone, tmp_path):
    """gpu_check flips checkpointing on a policy built without it (and back): the unfrozen Stage 1 then
    keeps fewer activations for the backward pass, and as many again once it is off."""
    from tests.policy.factories import small_policy, vla_overrides

    assets = {
        "tokenizer": miniature.save_tokenizer(tmp_path / "t"),
        "smolvlm": miniature.save_smolvlm(tmp_path / "s"),
    }
    gpu_check = load_gpu_check()
    policy = small_policy(**vla_overrides(backbone, assets), stage="1")
    policy.train()
    assert not policy.backbone_frozen
    off = _saved_activation_bytes(policy)
    assert gpu_check.set_checkpointing(policy, True)
    on = _saved_activation_bytes(policy)
    assert gpu_check.set_checkpointing(policy, False)
    assert on < 0.8 * off, (on, off)
    assert _saved_activation_bytes(policy) == off


@pytest.mark.parametrize("backbone", ["pi05", "smolvla"])
def test_full_size_prompt_path_runs_on_the_stand_ins(backbone, tmp_path):
    """`--size full` without the real tokenizer / SmolVLM offline: the stand-ins of the real vocabulary size
    are used, the JSON says so, and the real preprocessor (π0.5's state tokens / SmolVLA's newline task,
    then the tokenizer) writes prompt ids inside that vocabulary. No model is built."""
    gpu_check = load_gpu_check()
    args = gpu_check.parse_args(["--backbone", backbone, "--device", "cpu"])
    config, report = gpu_check.build_config(args, tmp_path)
    if report["tokenizer"]["kind"] == "real":
        pytest.skip(f"the real {report['tokenizer']['name']} is available offline here")
    vocab = standins.PALIGEMMA_VOCAB_SIZE if backbone == "pi05" else standins.SMOLVLM2_500M_TEXT["vocab_size"]
    assert report["tokenizer"]["kind"] == "stand-in" and report["tokenizer"]["vocab_size"] == vocab
    real = (
        "google/paligemma-3b-pt-224" if backbone == "pi05" else "HuggingFaceTB/SmolVLM2-500M-Video-Instruct"
    )
    assert report["tokenizer"]["note"].startswith(f"{real}: ")  # why the real one was not used
    if backbone == "smolvla":
        assert report["vlm"]["kind"] == "stand-in" and config.vlm_model_name == report["vlm"]["name"]
        assert config.smolvla_vlm_layers == standins.SMOLVLA_VLM_LAYERS and config.vla_image_size == 512
    else:
        assert config.pi05_size == "full" and config.vla_image_size == 224
    inputs = gpu_check.Inputs(config, torch.device("cpu"), use_tokenizer=True, vocab_size=vocab)
    assert inputs.pre is not None  # the real preprocessor, not the random-id fallback
    batch = inputs(2, training=True)
    tokens, mask = batch["observation.language.tokens"], batch["observation.language.attention_mask"].bool()
    assert tokens.shape == (2, inputs.length) and int(tokens.max()) < vocab
    valid = int(mask[0].sum())
    # π0.5's prompt carries the 12 state bins; SmolVLA's is the task alone.
    assert valid >= (4 + 12 if backbone == "pi05" else 4)
    assert batch["observation.images.global"].shape[-1] == config.vla_image_size


def test_the_cpu_peak_is_reset_between_measurements():
    """A measurement's CPU peak is its own: memory freed before the reset does not count."""
    import numpy as np

    gpu_check = load_gpu_check()
    cpu = torch.device("cpu")
    block = np.ones(300 * 2**20 // 8)  # 300 MiB, touched
    with_block = gpu_check.peak_mib(cpu)
    del block
    gpu_check.reset_peak(cpu)
    assert gpu_check.peak_mib(cpu) < with_block - 250


def test_the_wheels_gpu_check_sh_carries_are_locked_and_git_ignored():
    """gpu_check.sh's CARRIED list (which benchmarks/gpu_wheels.sh downloads by uv.lock's version and wheel
    hashes) names packages of uv.lock that have wheels there, once each; .whl/ stays out of git."""
    import re
    import tomllib

    root = SCRIPT.parents[1]
    text = (root / "benchmarks" / "gpu_check.sh").read_text()
    block = text[text.index("\nCARRIED=(\n") :].split("\n)\n")[0].splitlines()[2:]
    carried = [line.split()[0] for line in block if line.strip()]
    norm = lambda name: re.sub(r"[-_.]+", "-", name).lower()  # noqa: E731
    lock = {norm(p["name"]): p for p in tomllib.loads((root / "uv.lock").read_text())["package"]}
    assert {"lerobot", "transformers", "mujoco"} <= set(carried) and len(set(carried)) == len(carried)
    for name in carried:
        assert lock[norm(name)].get("wheels"), name
    assert "/.whl/" in (root / ".gitignore").read_text().splitlines()


def test_a_cpu_phase_that_cannot_fit_is_refused_or_run_without_adamw_before_its_first_step(tmp_path):
    gpu_check = load_gpu_check()
    steps = []
    real = gpu_check.train_steps
    gpu_check.train_steps = lambda policy, optimizer, *a: (
        steps.append(optimizer) or real(policy, optimizer, *a)
    )
    out = tmp_path / "gpu_check.json"
    argv = ["--size", "tiny", "--device", "cpu", "--batch-sizes", "2", "--latency-repeats", "2"]
    argv += ["--warmup", "0", "--train-steps", "2", "--phases", "stage1_vlm_frozen", "--out", str(out)]

    gpu_check.mem_available_mib = lambda: 1e-6  # not even the gradients fit
    gpu_check.main(argv)
    phase = json.loads(out.read_text())["train_step"]["stage1_vlm_frozen"]
    assert not steps and "AdamW states" in phase["skipped"] and "batch_2" not in phase

    grads_mib = phase["trainable_params"] * 4 / 2**20  # the miniature trains float32 parameters
    gpu_check.mem_available_mib = lambda: 2.5 * grads_mib / 0.9  # gradients fit, AdamW's two moments do not
    gpu_check.main(argv)
    report = json.loads(out.read_text())
    phase = report["train_step"]["stage1_vlm_frozen"]
    assert steps == [None] and phase["optimizer"].startswith("none, forward + backward only")
    assert phase["batch_2"]["loss_finite"] and phase["batch_2"].keys() >= TIMING
    assert report["latency_batch1"]["ddim10"]["chunk_finite"]  # inference needs no optimizer: it still runs
