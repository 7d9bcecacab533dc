"""Checkpoints: reload fidelity, the committed artefact, the step buffer and freeze across resume, LRs."""

import pytest
import torch

from lerobot_index.modeling_index import IndexPolicy
from tests.policy import artifact
from tests.policy.factories import observation, small_config, small_policy, training_batch


def _actions(policy, seed=0):
    policy.eval()
    torch.manual_seed(seed)
    return policy.predict_action_chunk(observation())


@pytest.mark.parametrize("overrides", [{"stage": "2"}, {"head": "native"}, {"hand_decoder": "mlp"}])
def test_save_then_load_gives_identical_actions_under_a_fixed_seed(tmp_path, overrides):
    policy = small_policy(**overrides)
    policy.save_pretrained(tmp_path)
    loaded = IndexPolicy.from_pretrained(tmp_path)
    assert torch.equal(_actions(policy), _actions(loaded))


def test_committed_artifact_outputs_still_match():
    policy = IndexPolicy.from_pretrained(artifact.ARTIFACT)
    got, want = artifact.reference_outputs(policy), artifact.expected()
    for key in want:
        torch.testing.assert_close(got[key], want[key], rtol=1e-4, atol=1e-5, msg=key)


def test_resume_restores_the_step_buffer_and_the_freeze_state(tmp_path):
    policy = small_policy(freeze_backbone_steps=3)
    encoder = policy.model.encoder_parameters()
    assert not any(p.requires_grad for p in encoder)
    policy.update()
    policy.update()
    policy.save_pretrained(tmp_path)

    resumed = IndexPolicy.from_pretrained(tmp_path)
    assert int(resumed.train_step) == 2
    assert not any(p.requires_grad for p in resumed.model.encoder_parameters())
    resumed.update()
    assert int(resumed.train_step) == 3
    assert all(p.requires_grad for p in resumed.model.encoder_parameters())


def test_loading_past_the_freeze_unfreezes_right_away(tmp_path):
    policy = small_policy(freeze_backbone_steps=1)
    policy.update()
    policy.save_pretrained(tmp_path)
    resumed = IndexPolicy.from_pretrained(tmp_path)
    assert all(p.requires_grad for p in resumed.model.encoder_parameters())
    assert resumed.forward(training_batch())[1]["backbone_frozen"] == 0.0


def test_stage2_started_from_a_stage1_checkpoint_restarts_the_step_count(tmp_path):
    stage1 = small_policy()
    for _ in range(4):
        stage1.update()
    stage1.save_pretrained(tmp_path)
    config = small_config(stage="2")
    stage2 = IndexPolicy.from_pretrained(tmp_path, config=config)
    assert int(stage2.train_step) == 0 and int(stage2.train_stage) == 2
    torch.testing.assert_close(
        stage2.model.backbone.expert.action_out.weight, stage1.model.backbone.expert.action_out.weight
    )


def test_stage1_checkpoint_field_initialises_a_fresh_stage2_run(tmp_path):
    stage1 = small_policy(seed=1)
    stage1.save_pretrained(tmp_path)
    stage2 = small_policy(seed=2, stage="2", stage1_checkpoint=str(tmp_path))
    for a, b in zip(stage1.state_dict().values(), stage2.state_dict().values(), strict=True):
        if a.dtype.is_floating_point:
            assert torch.equal(a, b)
    assert int(stage2.train_step) == 0


@pytest.mark.parametrize(
    ("stage", "expected"),
    [
        ("1", {"stage1_head": 1e-3, "backbone": 2e-3, "hand_decoder": 3e-3}),
        ("2", {"hand_decoder": 3e-3, "stage1_head": 4e-6, "backbone": 4e-6}),
        ("joint", {"stage1_head": 1e-3, "backbone": 1e-3, "hand_decoder": 1e-3}),
    ],
)
def test_param_groups_carry_the_configured_learning_rates(stage, expected):
    policy = small_policy(stage=stage, lr=1e-3, backbone_lr=2e-3, decoder_lr=3e-3, upstream_lr=4e-6)
    groups = policy.get_optim_params()
    assert {g["name"]: g["lr"] for g in groups} == expected
    assert groups[0]["name"] == ("hand_decoder" if stage == "2" else "stage1_head")  # the logged LR
    grouped = [id(p) for g in groups for p in g["params"]]
    assert sorted(grouped) == sorted(id(p) for p in policy.parameters())  # each parameter exactly once


def test_param_groups_keep_frozen_parameters():
    policy = small_policy(freeze_backbone_steps=10)
    backbone = next(g for g in policy.get_optim_params() if g["name"] == "backbone")
    assert backbone["params"] and not any(p.requires_grad for p in backbone["params"])


def test_vision_only_stage2_starts_from_a_full_stage1_checkpoint(tmp_path):
    stage1 = small_policy(seed=1)
    stage1.save_pretrained(tmp_path)
    stage2 = small_policy(seed=2, stage="2", vision_only=True, stage1_checkpoint=str(tmp_path))
    torch.testing.assert_close(
        stage2.model.backbone.expert.action_out.weight, stage1.model.backbone.expert.action_out.weight
    )
