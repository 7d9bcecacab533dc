"""VLA backbones' weights: LoRA adapters and the freeze schedule, checkpoints, pretrained VLA checkpoints
(a local directory and a Hub id from the Hugging Face cache, one code path)."""

import re
import shutil

import pytest
import torch

from lerobot_index.modeling_index import IndexPolicy
from tests.policy.factories import (
    language,
    observation,
    parameters_with_gradients,
    small_policy,
    training_batch,
)

RANK = 4


def _trained_a_step(policy: IndexPolicy, seed: int = 0) -> IndexPolicy:
    """One optimizer step, so LoRA's zero-initialised B matrices (and every head) move."""
    optimizer = torch.optim.Adam([p for p in policy.parameters() if p.requires_grad], lr=1e-2)
    loss, _ = policy(language(training_batch(seed=seed)))
    loss.backward()
    optimizer.step()
    policy.update()
    return policy


def _actions(policy: IndexPolicy, seed: int = 3) -> torch.Tensor:
    policy.eval()
    torch.manual_seed(seed)
    actions = policy.predict_action_chunk(language(observation()))
    assert torch.isfinite(actions).all()
    return actions


def _expected_lora_parameters(module: torch.nn.Module, targets: str, rank: int) -> int:
    """Independent count: r·(in + out) for every Linear whose full name matches PEFT's target regex."""
    pattern = re.compile(targets)
    return sum(
        rank * (layer.in_features + layer.out_features)
        for name, layer in module.named_modules()
        if isinstance(layer, torch.nn.Linear) and pattern.fullmatch(name)
    )


def test_lora_adds_rank_times_in_plus_out_parameters_per_adapted_layer(vla):
    plain = small_policy(**vla[1]).model.backbone
    adapted = small_policy(**vla[1], lora_rank=RANK).model.backbone
    lora = sum(p.numel() for name, p in adapted.named_parameters() if ".lora_" in name)
    expected = _expected_lora_parameters(plain.vla, type(plain).default_lora_targets, RANK)
    assert lora == expected > 0


def test_lora_frozen_phase_trains_only_the_adapters_and_the_new_heads(vla):
    policy = small_policy(**vla[1], lora_rank=RANK, freeze_backbone_steps=5)
    trained = {name for name, p in policy.named_parameters() if id(p) in map(id, policy.trained_parameters())}
    outside = {n for n in trained if ".lora_" not in n and not n.startswith("model.decoder.")}
    assert not outside
    assert any(".lora_" in n for n in trained) and any(n.startswith("model.decoder.") for n in trained)
    # What a backward pass reaches: the adapters only (Stage 1 does not run the hand decoder).
    reached = parameters_with_gradients(policy, language(training_batch()))
    assert reached and reached <= trained and all(".lora_" in n for n in reached)


def test_schedule_unfreezes_the_vlm_at_the_configured_step_and_never_the_adapted_weights(vla):
    policy = small_policy(**vla[1], lora_rank=RANK, freeze_backbone_steps=2)
    backbone = policy.model.backbone
    vlm = backbone.encoder_parameters()
    wrapped = [p for name, p in backbone.vla.named_parameters() if ".base_layer." in name]
    seen = []
    for _ in range(3):
        trained = {id(p) for p in policy.trained_parameters()}
        seen.append((all(id(p) in trained for p in vlm), any(id(p) in trained for p in wrapped)))
        policy.update()
    assert seen == [(False, False), (False, False), (True, False)]
    reached = parameters_with_gradients(policy, language(training_batch()))
    prefix = type(backbone).encoder_prefix
    assert any(prefix in n and ".lora_" not in n for n in reached)  # the VLM itself trains now
    assert not any(".base_layer." in n for n in reached)


def test_lora_checkpoint_reloads_and_acts_identically(vla, tmp_path):
    policy = _trained_a_step(small_policy(**vla[1], lora_rank=RANK))
    assert any(p.abs().sum() > 0 for n, p in policy.named_parameters() if ".lora_B." in n)
    policy.save_pretrained(tmp_path)
    reloaded = IndexPolicy.from_pretrained(tmp_path)
    torch.testing.assert_close(_actions(reloaded), _actions(policy), rtol=0, atol=0)


def _vla_state(policy: IndexPolicy) -> dict:
    return {k: v.clone() for k, v in policy.model.backbone.vla.state_dict().items()}


@pytest.fixture
def lerobot_checkpoint(vla, tmp_path):
    """A trained LeRobot VLA checkpoint (as `lerobot/pi05_base` is one), saved by LeRobot itself."""
    source = _trained_a_step(small_policy(seed=1, **vla[1]))
    source.model.backbone.lerobot_policy.save_pretrained(tmp_path / "vla_checkpoint")
    return tmp_path / "vla_checkpoint", _vla_state(source)


def test_pretrained_backbone_loads_a_local_lerobot_checkpoint(vla, lerobot_checkpoint):
    path, expected = lerobot_checkpoint
    loaded = _vla_state(small_policy(seed=2, **vla[1], pretrained_backbone_path=str(path)))
    assert loaded.keys() == expected.keys()
    assert all(torch.equal(loaded[k], expected[k]) for k in expected)


def test_pretrained_backbone_loads_a_hub_id_from_the_hugging_face_cache(vla, lerobot_checkpoint, monkeypatch):
    # The layout huggingface_hub writes when it downloads `local/tiny_vla`; with HF_HUB_OFFLINE=1 the id
    # resolves from it through the same call that resolves a directory.
    import huggingface_hub.constants

    path, expected = lerobot_checkpoint
    cache = path.parent / "hub"
    revision = "0123456789abcdef0123456789abcdef01234567"
    snapshot = cache / "models--local--tiny_vla" / "snapshots" / revision
    shutil.copytree(path, snapshot)
    (cache / "models--local--tiny_vla" / "refs").mkdir()
    (cache / "models--local--tiny_vla" / "refs" / "main").write_text(revision)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(cache))
    loaded = _vla_state(small_policy(seed=2, **vla[1], pretrained_backbone_path="local/tiny_vla"))
    assert all(torch.equal(loaded[k], expected[k]) for k in expected)


def test_a_backbone_path_without_weights_is_a_clear_error(vla, tmp_path):
    with pytest.raises(FileNotFoundError, match=r"pretrained_backbone_path=.*no model\.safetensors"):
        small_policy(**vla[1], pretrained_backbone_path=str(tmp_path))


def test_a_checkpoint_of_another_vla_is_refused(vla_assets, tmp_path):
    from tests.policy.factories import vla_overrides

    smolvla = small_policy(**vla_overrides("smolvla", vla_assets))
    smolvla.model.backbone.lerobot_policy.save_pretrained(tmp_path)
    with pytest.raises(ValueError, match=r"not a checkpoint of this PI05Policy|missing from the checkpoint"):
        small_policy(**vla_overrides("pi05", vla_assets), pretrained_backbone_path=str(tmp_path))


def test_saved_index_policy_does_not_reread_the_backbone_checkpoint(vla, lerobot_checkpoint, tmp_path):
    path, _ = lerobot_checkpoint
    policy = _trained_a_step(small_policy(**vla[1], pretrained_backbone_path=str(path)))
    policy.save_pretrained(tmp_path / "index")
    shutil.rmtree(path)  # the InDex checkpoint alone must be enough
    reloaded = IndexPolicy.from_pretrained(tmp_path / "index")
    torch.testing.assert_close(_actions(reloaded), _actions(policy), rtol=0, atol=0)


def _gradients(policy: IndexPolicy) -> dict:
    policy.train()
    torch.manual_seed(5)
    loss, _ = policy(language(training_batch()))
    loss.backward()
    return {n: p.grad.clone() for n, p in policy.named_parameters() if p.grad is not None}


@pytest.mark.parametrize("stage", ["1", "2"])
def test_gradient_checkpointing_gives_the_same_gradients(vla, stage):
    plain = _gradients(small_policy(**vla[1], stage=stage))
    checkpointed = _gradients(small_policy(**vla[1], stage=stage, gradient_checkpointing=True))
    assert plain.keys() == checkpointed.keys() and plain
    for name in plain:
        torch.testing.assert_close(checkpointed[name], plain[name], rtol=1e-4, atol=1e-6, msg=name)


def test_bfloat16_vla_trains_with_finite_loss_and_float32_decoder(vla):
    policy = small_policy(**vla[1], vla_dtype="bfloat16")
    vlm_dtypes = {p.dtype for p in policy.model.encoder_parameters()}
    assert torch.bfloat16 in vlm_dtypes
    assert all(p.dtype == torch.float32 for p in policy.model.decoder_parameters())
    loss, _ = policy(language(training_batch()))
    loss.backward()
    assert torch.isfinite(loss)
    policy.eval()
    assert torch.isfinite(policy.predict_action_chunk(language(observation()))).all()


def _saved_activation_bytes(policy: IndexPolicy) -> int:
    """Bytes autograd keeps for the backward pass of one Stage-2 loss (what checkpointing trades away)."""
    saved = []

    def pack(tensor):
        saved.append(tensor.numel() * tensor.element_size())
        return tensor

    policy.train()
    torch.manual_seed(5)
    with torch.autograd.graph.saved_tensors_hooks(pack, lambda tensor: tensor):
        policy(language(training_batch()))
    return sum(saved)


def test_gradient_checkpointing_keeps_fewer_activations(vla):
    plain = _saved_activation_bytes(small_policy(**vla[1], stage="2"))
    checkpointed = _saved_activation_bytes(small_policy(**vla[1], stage="2", gradient_checkpointing=True))
    assert checkpointed < 0.5 * plain, (checkpointed, plain)
