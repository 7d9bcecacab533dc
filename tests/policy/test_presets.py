"""Every `policies_configs/` preset parses as lerobot-train's TrainPipelineConfig, as the variant it names;
the π0.5 / SmolVLA presets carry the paper's hyper-parameters and build a policy (miniature sizes swapped in
for the weights that need a download)."""

import dataclasses
import json
import subprocess

import lerobot.policies  # noqa: F401  registers LeRobot's own policy types (act, diffusion)
import pytest
import torch
from lerobot.configs.train import TrainPipelineConfig
from lerobot_index.policies_configs import PRESETS_DIR as PRESETS

from tests.policy.factories import language, observation, small_config, training_batch, vla_overrides
from tests.policy.test_end_to_end import BIN, ENV

VARIANTS = {
    "index_full_stage1": {"stage": "1", "head": "index", "use_gamma": True, "vision_only": False},
    "index_full_stage2": {"stage": "2", "head": "index", "hand_decoder": "diffusion"},
    "index_native": {"head": "native"},
    "index_direct_projection": {"head": "direct_projection"},
    "index_vision_only_stage2": {"stage": "2", "vision_only": True},
    "index_coupled": {"stage": "joint", "stage1_checkpoint": None},
    "index_mlp_hand_stage2": {"stage": "2", "hand_decoder": "mlp"},
    "index_no_gamma_stage1": {"stage": "1", "use_gamma": False},
    "index_no_gamma_stage2": {"stage": "2", "use_gamma": False},
    "act_baseline": {
        "type": "act",
        "pretrained_backbone_weights": None,
        "chunk_size": 8,
        "n_action_steps": 6,
    },
    "diffusion_baseline": {"type": "diffusion", "pretrained_backbone_weights": None, "horizon": 8},
}
# The paper's protocol (Table "InDex interface and training configuration") on its two pretrained VLAs.
PAPER = {
    "horizon": 8,
    "n_action_steps": 6,
    "num_train_timesteps": 100,
    "noise_scheduler": "DDPM",
    "num_inference_steps": 100,
    "lora_rank": 16,
    "lora_alpha": 32,
    "vla_dtype": "bfloat16",
}
STAGE = {
    "1": {"stage": "1", "freeze_backbone_steps": 5000, "lr": 1e-4, "backbone_lr": 1e-4},
    "2": {"stage": "2", "decoder_lr": 1e-4, "upstream_lr": 1e-6},
}
BACKBONE = {
    "pi05": {
        "backbone": "pi05",
        "pi05_size": "full",
        "pretrained_backbone_path": "lerobot/pi05_base",
        "vla_image_size": 224,
    },
    "smolvla": {
        "backbone": "smolvla",
        "pretrained_backbone_path": "lerobot/smolvla_base",
        "vlm_model_name": "HuggingFaceTB/SmolVLM2-500M-Video-Instruct",
        "smolvla_vlm_layers": 16,
    },
}
VLA_PRESETS = {
    f"index_{vla}_stage{stage}": {**PAPER, **STAGE[stage], **BACKBONE[vla], "head": "index"}
    for vla in BACKBONE
    for stage in STAGE
}
VARIANTS.update(VLA_PRESETS)


def _parse(name: str) -> TrainPipelineConfig:
    return TrainPipelineConfig.from_pretrained(PRESETS / f"{name}.json", cli_args=["--dataset.root=/nowhere"])


def test_every_preset_file_is_listed_here():
    # compare_*.json are `lerobot-index compare` configurations (tests/analysis/test_compare.py)
    presets = [p.stem for p in PRESETS.glob("*.json") if not p.stem.startswith("compare_")]
    assert sorted(presets) == sorted(VARIANTS)


@pytest.mark.parametrize("name", VARIANTS)
def test_preset_parses_as_the_variant_it_names(name):
    policy = _parse(name).policy
    expected = {"type": "index", "push_to_hub": False, **VARIANTS[name]}
    assert {k: getattr(policy, k) for k in expected} == expected


@pytest.mark.slow
@pytest.mark.parametrize("name", ["index_full_stage1", "act_baseline", "diffusion_baseline"])
def test_preset_trains_with_lerobot_train(policy_dataset, tmp_path, name):
    run = subprocess.run(
        [
            str(BIN / "lerobot-train"),
            f"--config_path={PRESETS / f'{name}.json'}",
            f"--dataset.repo_id={policy_dataset.repo_id}",
            f"--dataset.root={policy_dataset.root}",
            "--steps=2",
            "--batch_size=2",
            f"--output_dir={tmp_path / 'out'}",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env=ENV,
    )
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    assert (tmp_path / "out/checkpoints/last/pretrained_model/model.safetensors").is_file()


@pytest.mark.parametrize("name", VLA_PRESETS)
def test_vla_preset_trains_at_the_papers_batch_and_updates(name):
    cfg = _parse(name)
    assert (cfg.batch_size, cfg.steps) == (128, 60_000)  # lerobot-train flags, as in every preset
    # The file asks for a GPU (LeRobot falls back to the CPU with a warning where there is none).
    assert json.loads((PRESETS / f"{name}.json").read_text())["policy"]["device"] == "cuda"


@pytest.mark.parametrize("name", VLA_PRESETS)
def test_vla_preset_builds_a_policy_with_miniature_sizes(name, vla_assets):
    from lerobot_index.modeling_index import IndexPolicy

    policy_cfg = _parse(name).policy
    backbone = policy_cfg.backbone
    # Only what needs a download is swapped: sizes, the tokenizer / VLM assets, the pretrained weights.
    overrides = {**vla_overrides(backbone, vla_assets), "pretrained_backbone_path": None, "device": "cpu"}
    config = dataclasses.replace(policy_cfg, **overrides)
    features = small_config()  # the env's cameras, state, hand history and action
    config.input_features, config.output_features = features.input_features, features.output_features
    torch.manual_seed(0)
    policy = IndexPolicy(config)
    assert any(".lora_" in n for n, _ in policy.named_parameters())
    if config.stage == "1":  # the VLM frozen for the first 5k updates
        assert policy.backbone_frozen
        trained = {id(p) for p in policy.trained_parameters()}
        assert not any(id(p) in trained for p in policy.model.encoder_parameters())
    else:  # Stage 2: everything upstream at 1e-6
        groups = {g["name"]: g["lr"] for g in policy.get_optim_params()}
        assert groups == {"hand_decoder": 1e-4, "stage1_head": 1e-6, "backbone": 1e-6}
    loss, _ = policy.forward(language(training_batch()))
    assert torch.isfinite(loss)
    policy.eval()
    assert policy.predict_action_chunk(language(observation())).shape == (2, 8, 12)
