"""Checkpoints: reload fidelity, the committed artefact, the step buffer and freeze across resume, LRs."""

import pytest
import torch

from lerobot_index.modeling_index import IndexPolicy
from tests.policy import artifact
from tests.policy.factories import (
    observation,
    parameters_with_gradients,
    small_config,
    small_policy,
    training_batch,
)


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


def _encoder_trains(policy) -> bool:
    """Whether a backward pass reaches the encoder (all of it or none of it, as `trained_parameters` says).
    Its weights keep `requires_grad` either way: DDP and LeRobot's EMA take the trainable ones at start."""
    encoder = {
        name for name, p in policy.named_parameters() if id(p) in map(id, policy.model.encoder_parameters())
    }
    assert all(p.requires_grad for p in policy.model.encoder_parameters())
    reached = parameters_with_gradients(policy, training_batch()) & encoder
    assert reached in (set(), encoder)
    listed = {id(p) for p in policy.trained_parameters()} & {id(p) for p in policy.model.encoder_parameters()}
    assert bool(listed) == bool(reached)
    return bool(reached)


def test_resume_restores_the_step_buffer_and_the_freeze_state(tmp_path):
    policy = small_policy(freeze_backbone_steps=3)
    assert not _encoder_trains(policy)
    policy.update()
    policy.update()
    policy.save_pretrained(tmp_path)

    resumed = IndexPolicy.from_pretrained(tmp_path)
    assert int(resumed.train_step) == 2
    assert not _encoder_trains(resumed)
    resumed.update()
    assert int(resumed.train_step) == 3
    assert _encoder_trains(resumed)


def test_loading_past_the_freeze_unfreezes_right_away(tmp_path):
    policy = small_policy(freeze_backbone_steps=1)
    policy.update()
    policy.save_pretrained(tmp_path)
    resumed = IndexPolicy.from_pretrained(tmp_path)
    assert _encoder_trains(resumed)
    assert resumed.forward(training_batch())[1]["backbone_frozen"] == 0.0


def test_a_frozen_encoder_is_left_unchanged_by_an_optimizer_step():
    policy = small_policy(freeze_backbone_steps=5)
    optimizer = torch.optim.AdamW(policy.get_optim_params(), weight_decay=0.1)
    encoder = [p.detach().clone() for p in policy.model.encoder_parameters()]
    expert = policy.model.backbone.expert.action_out.weight.detach().clone()
    policy.forward(training_batch())[0].backward()
    optimizer.step()
    assert all(torch.equal(a, p) for a, p in zip(encoder, policy.model.encoder_parameters(), strict=True))
    assert not torch.equal(expert, policy.model.backbone.expert.action_out.weight)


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
    assert backbone["params"] and all(p.requires_grad for p in backbone["params"])
    assert not {id(p) for p in backbone["params"]} & {id(p) for p in policy.trained_parameters()}


def test_vision_only_stage2_starts_from_a_full_stage1_checkpoint(tmp_path):
    stage1 = small_policy(seed=1)
    stage1.save_pretrained(tmp_path)
    stage2 = small_policy(seed=2, stage="2", vision_only=True, stage1_checkpoint=str(tmp_path))
    torch.testing.assert_close(
        stage2.model.backbone.expert.action_out.weight, stage1.model.backbone.expert.action_out.weight
    )


def test_a_state_only_policy_reloads_and_acts_identically(tmp_path):
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.utils.constants import OBS_ENV_STATE

    config = small_config(stage="2")
    config.input_features = {
        k: v for k, v in config.input_features.items() if not k.startswith("observation.images.")
    }
    config.input_features[OBS_ENV_STATE] = PolicyFeature(FeatureType.ENV, (13,))
    torch.manual_seed(0)
    policy = IndexPolicy(config)
    policy.save_pretrained(tmp_path)
    loaded = IndexPolicy.from_pretrained(tmp_path)
    assert not loaded.config.image_features
    obs = {k: v for k, v in observation().items() if not k.startswith("observation.images.")}
    obs[OBS_ENV_STATE] = torch.randn(2, 13, generator=torch.Generator().manual_seed(1))
    chunks = []
    for p in (policy, loaded):
        p.eval()
        torch.manual_seed(0)
        chunks.append(p.predict_action_chunk(dict(obs)))
    assert chunks[0].shape == (2, config.horizon, 12) and torch.equal(chunks[0], chunks[1])


@pytest.mark.parametrize("in_graph", [True, False])
def test_stage2_back_propagates_into_stage1_only_when_it_stays_in_the_graph(in_graph):
    policy = small_policy(stage="2", stage1_in_graph=in_graph)
    reached = parameters_with_gradients(policy, training_batch())
    expert = {f"model.backbone.expert.{n}" for n, _ in policy.model.backbone.expert.named_parameters()}
    assert any(n.startswith("model.decoder.") for n in reached)
    assert bool(reached & expert) == in_graph
