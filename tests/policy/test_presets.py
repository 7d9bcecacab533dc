"""Every `policies_configs/` preset parses as lerobot-train's TrainPipelineConfig, as the variant it names."""

import subprocess
from pathlib import Path

import lerobot.policies  # noqa: F401  registers LeRobot's own policy types (act, diffusion)
import pytest
from lerobot.configs.train import TrainPipelineConfig

from tests.policy.test_end_to_end import BIN, ENV

PRESETS = Path(__file__).resolve().parents[2] / "policies_configs"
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


def _parse(name: str) -> TrainPipelineConfig:
    return TrainPipelineConfig.from_pretrained(PRESETS / f"{name}.json", cli_args=["--dataset.root=/nowhere"])


def test_every_preset_file_is_listed_here():
    assert sorted(p.stem for p in PRESETS.glob("*.json")) == sorted(VARIANTS)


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
