"""What the Stage-2 decoder is conditioned on, per variant."""

import torch

from lerobot_index.features import EEF_DIMS
from lerobot_index.intent.processor import INDEX_GAMMA_TARGET
from tests.policy.factories import observation, small_policy, training_batch


def _decoder_condition(policy, batch, seed=0):
    """The condition the decoder's loss receives in one training forward (fixed RNG)."""
    seen = []
    original = policy.model.decoder.loss

    def spy(target, cond, valid):
        seen.append(cond)
        return original(target, cond, valid)

    policy.model.decoder.loss = spy
    torch.manual_seed(seed)
    policy.forward(batch)
    policy.model.decoder.loss = original
    (cond,) = seen
    return cond


def test_stage2_condition_ignores_the_batchs_eef_and_gamma_targets():
    policy = small_policy(stage="2")
    batch = training_batch()
    base = _decoder_condition(policy, batch)
    batch["action"][..., :EEF_DIMS] = torch.randn_like(batch["action"][..., :EEF_DIMS])
    batch[INDEX_GAMMA_TARGET] = 1.0 - batch[INDEX_GAMMA_TARGET]
    changed = _decoder_condition(policy, batch)
    assert torch.equal(base.global_cond, changed.global_cond)
    assert torch.equal(base.local_cond, changed.local_cond)


def test_stage2_condition_follows_the_stage1_prediction():
    policy = small_policy(stage="2")
    batch = training_batch()
    base = _decoder_condition(policy, batch)
    with torch.no_grad():
        policy.model.backbone.expert.action_out.bias += 0.5  # a different Stage-1 prediction
    changed = _decoder_condition(policy, batch)
    assert base.local_cond.shape[-1] == EEF_DIMS + 1  # [â_eef, γ̂] per step
    assert not torch.allclose(base.local_cond, changed.local_cond)


def test_stage2_condition_is_the_sampled_stage1_chunk_step_by_step():
    policy = small_policy(stage="2")
    batch = training_batch()
    cond = _decoder_condition(policy, batch, seed=3)
    torch.manual_seed(3)
    context = policy.model.backbone.encode(batch)
    eef, gamma = policy.model.stage1_sample(context)
    torch.testing.assert_close(cond.local_cond, torch.cat([eef, gamma[..., None]], -1))


def test_stage2_loss_reaches_upstream_modules():
    policy = small_policy(stage="2")
    loss, _ = policy.forward(training_batch())
    loss.backward()
    assert policy.model.backbone.expert.action_out.weight.grad.abs().sum() > 0
    assert policy.model.backbone.cameras[0].out.weight.grad.abs().sum() > 0


def test_without_gamma_the_decoder_sees_only_the_eef_chunk():
    policy = small_policy(stage="2", use_gamma=False)
    assert policy.model.flow.dim == EEF_DIMS
    cond = _decoder_condition(policy, training_batch(), seed=1)
    torch.manual_seed(1)
    eef, gamma = policy.model.stage1_sample(policy.model.backbone.encode(training_batch()))
    assert gamma is None
    torch.testing.assert_close(cond.local_cond, eef)


def test_vision_only_decoder_output_does_not_depend_on_stage1():
    policy = small_policy(stage="2", vision_only=True).eval()
    obs = observation()
    torch.manual_seed(0)
    base = policy.predict_action_chunk(obs)
    with torch.no_grad():
        policy.model.backbone.expert.action_out.bias += 0.5
    torch.manual_seed(0)
    changed = policy.predict_action_chunk(obs)
    assert _decoder_condition(policy, training_batch()).local_cond is None
    assert torch.equal(base[..., EEF_DIMS:], changed[..., EEF_DIMS:])
    assert not torch.equal(base[..., :EEF_DIMS], changed[..., :EEF_DIMS])


def test_native_predicts_all_12_dims_from_one_flow_head():
    policy = small_policy(head="native").eval()
    assert policy.model.decoder is None and policy.model.flow.dim == 12
    obs = observation()
    torch.manual_seed(0)
    base = policy.predict_action_chunk(obs)
    with torch.no_grad():
        policy.model.backbone.expert.action_out.bias[EEF_DIMS:] += 0.5  # only the head's hand outputs
    torch.manual_seed(0)
    changed = policy.predict_action_chunk(obs)
    assert base.shape == (2, 8, 12)
    assert not torch.equal(base[..., EEF_DIMS:], changed[..., EEF_DIMS:])
    assert policy.last_gamma_chunk is None
