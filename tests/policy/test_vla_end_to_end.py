"""Miniature π0.5 / SmolVLA InDex through the commands a user runs: lerobot-train (Stage 1, Stage 2 with
InDex's LoRA or with LeRobot's own --peft.* path) and lerobot-eval on robosuite_dex, offline."""

import json

import pytest

from tests.policy.factories import vla_overrides
from tests.policy.test_end_to_end import BIN, _run, _train


def _flags(overrides: dict) -> list[str]:
    return [f"--policy.{k}={v}" for k, v in overrides.items()]


def _eval(checkpoint, output) -> dict:
    _run(
        BIN / "lerobot-eval",
        f"--policy.path={checkpoint}",
        "--env.type=robosuite_dex",
        "--env.task=Lift",
        "--env.image_size=32",
        "--env.episode_length=8",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        "--eval.use_async_envs=false",
        "--policy.device=cpu",
        f"--output_dir={output}",
    )
    return json.loads((output / "eval_info.json").read_text())


@pytest.mark.slow
def test_pi05_with_lora_trains_both_stages_and_acts_in_lerobot_eval(policy_dataset, vla_assets, tmp_path):
    flags = _flags({**vla_overrides("pi05", vla_assets), "lora_rank": 4, "freeze_backbone_steps": 1})
    log = _train(policy_dataset, tmp_path / "stage1", "--policy.type=index", *flags, "--steps=2")
    # Step 1 trains the adapters with the VLM frozen; step 2 runs after the schedule opened it.
    assert "backbone_frozen:1.000" in log and "backbone_frozen:0.000" in log, log[-3000:]
    stage1 = tmp_path / "stage1/checkpoints/last/pretrained_model"
    _train(policy_dataset, tmp_path / "stage2", f"--policy.path={stage1}", "--policy.stage=2", "--steps=2")
    info = _eval(tmp_path / "stage2/checkpoints/last/pretrained_model", tmp_path / "eval")
    assert len(info["per_task"][0]["metrics"]["successes"]) == 1


@pytest.mark.slow
def test_smolvla_adapted_with_lerobots_peft_flags_reloads_in_lerobot_eval(
    policy_dataset, vla_assets, tmp_path
):
    flags = _flags(vla_overrides("smolvla", vla_assets))
    _train(policy_dataset, tmp_path / "stage1", "--policy.type=index", *flags, "--steps=2")
    stage1 = (tmp_path / "stage1/checkpoints/last/pretrained_model").resolve()
    log = _train(
        policy_dataset,
        tmp_path / "peft",
        f"--policy.path={stage1}",
        "--policy.stage=2",
        "--peft.r=4",
        "--steps=2",
    )
    adapter = tmp_path / "peft/checkpoints/last/pretrained_model"
    assert (adapter / "adapter_config.json").is_file(), log[-3000:]
    saved = json.loads((adapter / "adapter_config.json").read_text())
    assert saved["base_model_name_or_path"] == str(stage1)
    assert "model.decoder" in saved["modules_to_save"]
    info = _eval(adapter, tmp_path / "eval")
    assert len(info["per_task"][0]["metrics"]["successes"]) == 1


def test_lerobot_peft_refuses_a_fresh_policy_and_points_at_lora_rank(vla_assets):
    from tests.policy.factories import small_policy

    policy = small_policy(**vla_overrides("pi05", vla_assets))
    with pytest.raises(ValueError, match="lora_rank"):
        policy.wrap_with_peft(peft_cli_overrides={"r": 4})


def test_lerobot_peft_trains_only_the_experts_adapters_and_the_decoder(vla_assets, tmp_path):
    from lerobot_index.modeling_index import IndexPolicy
    from tests.policy.factories import small_policy

    small_policy(**vla_overrides("smolvla", vla_assets)).save_pretrained(tmp_path)
    peft = IndexPolicy.from_pretrained(tmp_path).wrap_with_peft(peft_cli_overrides={"r": 4})
    trainable = [n for n, p in peft.named_parameters() if p.requires_grad]
    adapters = [n for n in trainable if ".lora_" in n]
    assert adapters and all(".vla." in n and ("lm_expert" in n or ".action_" in n) for n in adapters)
    rest = [n for n in trainable if ".lora_" not in n]
    assert rest and all(".decoder.modules_to_save." in n for n in rest)
