import dataclasses
import json

import pytest
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import get_policy_class

from lerobot_index.configuration_index import IndexConfig
from tests.policy.factories import small_config


def test_get_policy_class_resolves_index_by_lerobots_naming_rule():
    from lerobot_index.modeling_index import IndexPolicy

    assert get_policy_class("index") is IndexPolicy


def test_config_round_trips_through_config_json(tmp_path):
    config = small_config(stage="2", use_gamma=False, gamma_shift=-3, noise_scheduler="DDIM")
    config._save_pretrained(tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["type"] == "index"
    loaded = PreTrainedConfig.from_pretrained(tmp_path)
    assert isinstance(loaded, IndexConfig)
    assert loaded.pretrained_path == tmp_path  # LeRobot 0.7 records where a config was loaded from
    assert dataclasses.replace(loaded, pretrained_path=None) == config


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("stage", "3"),
        ("head", "pi0"),
        ("hand_decoder", "transformer"),
        ("noise_scheduler", "PNDM"),
        ("decoder_prediction_type", "v_prediction"),
        ("n_action_steps", 9),
        ("gamma_label_smoothing", 0.5),
        ("decoder_down_dims", (8, 16, 32, 64)),
        ("num_inference_steps", 101),
    ],
)
def test_invalid_value_raises_value_error_naming_it(field, value):
    with pytest.raises(ValueError, match=field):
        IndexConfig(device="cpu", **{field: value})


def test_baseline_heads_refuse_a_second_stage():
    with pytest.raises(ValueError, match="native"):
        IndexConfig(device="cpu", head="native", stage="2")


def test_integer_stage_is_normalised_to_its_string():
    assert IndexConfig(device="cpu", stage=2).stage == "2"


@pytest.mark.parametrize(("field", "value"), [("scheduler_decay_steps", -1), ("scheduler_min_lr_ratio", 1.5)])
def test_a_wrong_lr_schedule_is_refused_at_construction(field, value):
    with pytest.raises(ValueError, match=field):
        small_config(**{field: value})


def test_the_cosine_schedule_decays_every_modules_lr_to_its_own_floor():
    import torch

    from lerobot_index.modeling_index import IndexPolicy

    config = small_config(
        lr=4e-4,
        backbone_lr=2e-4,
        scheduler_warmup_steps=10,
        scheduler_decay_steps=100,
        scheduler_min_lr_ratio=0.1,
    )
    policy = IndexPolicy(config)
    optimizer = torch.optim.AdamW(policy.get_optim_params())
    peak = [g["lr"] for g in optimizer.param_groups]
    assert len(set(peak)) == 3  # the per-module LRs: Stage-1 head, backbone, decoder
    scheduler = config.get_scheduler_preset().build(optimizer, num_training_steps=100)
    seen = []
    for _ in range(120):
        seen.append([g["lr"] for g in optimizer.param_groups])
        optimizer.step()
        scheduler.step()
    assert all(lr < p / 5 for lr, p in zip(seen[0], peak, strict=True))  # warm-up starts low
    assert all(max(s[i] for s in seen) > 0.95 * p for i, p in enumerate(peak))  # near each peak
    assert seen[-1] == pytest.approx([0.1 * p for p in peak])  # and holds a tenth of it after the decay
    assert small_config().get_scheduler_preset().type == "constant_with_warmup"  # the paper's: no decay
