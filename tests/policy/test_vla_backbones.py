"""`pi05` / `smolvla` backbones on miniatures (offline): LeRobot's VLA used through its parts."""

import pytest
import torch
from lerobot.policies.common.vla_utils import pad_vector
from lerobot.policies.factory import make_pre_post_processors

from lerobot_index.modeling_index import IndexPolicy
from tests.policy.factories import language, small_policy, training_batch
from tests.policy.test_training import _batches

STEPS = {"1": 60, "2": 150}
"""Updates per stage: the ε-prediction decoder falls slowest (as in test_training)."""
THRESHOLD = {"1": 0.7, "2": 0.85}


def _joint_forward_velocity_squared(backbone, name: str, batch: dict, x: torch.Tensor, time: torch.Tensor):
    """v̂² at (x, t) from the VLA's own joint (prefix + action tokens in one pass) training forward: with
    noise = actions = x, x_t = x and the target u = 0, so its per-element loss is v̂²."""
    tokens, masks = batch["observation.language.tokens"], batch["observation.language.attention_mask"]
    padded = pad_vector(x, backbone.max_action_dim)
    if name == "pi05":
        images, image_masks = backbone.lerobot_policy._preprocess_images(batch)
        loss = backbone.vla.forward(images, image_masks, tokens, masks, padded, padded, time)
    else:
        images, image_masks = backbone.lerobot_policy.prepare_images(batch)
        state = backbone.lerobot_policy.prepare_state(batch)
        loss = backbone.vla.forward(images, image_masks, tokens, masks, state, padded, padded, time)
    return loss[..., : x.shape[-1]]


def test_cached_two_pass_velocity_equals_the_vlas_joint_forward(vla):
    name, overrides = vla
    backbone = small_policy(**overrides).model.backbone
    batch = language(training_batch())
    x, time = torch.randn(2, 8, 7), torch.rand(2)
    with torch.no_grad():
        v = backbone.velocity(backbone.encode(batch), x, time)
        joint = _joint_forward_velocity_squared(backbone, name, batch, x, time)
    torch.testing.assert_close(v**2, joint, rtol=1e-4, atol=1e-5)


def test_stage1_loss_reaches_the_vlm_through_the_prefix_cache(vla):
    policy = small_policy(**vla[1])
    loss, _ = policy(language(training_batch()))
    loss.backward()
    vlm_grads = [p.grad.abs().sum() for p in policy.model.encoder_parameters() if p.grad is not None]
    assert vlm_grads and sum(vlm_grads) > 0


def test_repeated_expert_calls_on_one_context_agree(vla):
    # The expert must not grow or alter the prefix cache it is given (Stage 2 samples 10 steps over one).
    backbone = small_policy(**vla[1]).model.backbone
    context = backbone.encode(language(training_batch()))
    x, time = torch.randn(2, 8, 7), torch.rand(2)
    with torch.no_grad():
        first = backbone.velocity(context, x, time)
        second = backbone.velocity(context, x, time)
    torch.testing.assert_close(first, second)


def _overfit(dataset, overrides: dict, stage: str) -> list[float]:
    from lerobot_index.configuration_index import IndexConfig
    from tests.policy.factories import SMALL

    torch.manual_seed(0)
    config = IndexConfig(device="cpu", push_to_hub=False, **{**SMALL, **overrides, "stage": stage})
    batches = _batches(dataset, config)
    policy = IndexPolicy(config)
    optimizer = torch.optim.AdamW([{**g, "lr": 3e-3} for g in policy.get_optim_params()])
    losses = []
    for step in range(STEPS[stage]):
        loss, _ = policy.forward(batches[step % len(batches)])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        policy.update()
        losses.append(loss.item())
    return losses


@pytest.mark.parametrize("stage", ["1", "2"])
def test_loss_falls_on_a_dataset_through_the_real_tokenizing_preprocessor(vla, policy_dataset, stage):
    losses = _overfit(policy_dataset, vla[1], stage)
    assert all(torch.isfinite(torch.tensor(losses)))
    first, last = sum(losses[:10]) / 10, sum(losses[-10:]) / 10
    assert last < THRESHOLD[stage] * first, (first, last)


def test_predicts_a_12d_chunk_in_action_units_from_an_env_like_observation(vla, policy_dataset):
    policy = small_policy(**vla[1])
    pre, post = make_pre_post_processors(
        policy.config, dataset_stats=policy_dataset.meta.stats, dataset_meta=policy_dataset.meta
    )
    frame = policy_dataset[0]
    observation = {k: v[None] for k, v in frame.items() if k.startswith("observation.")}  # as the env's
    observation["task"] = [frame["task"]]
    policy.eval()
    chunk = post(policy.predict_action_chunk(pre(observation)))
    assert chunk.shape == (1, 8, 12)
    low, high = policy_dataset.meta.stats["action"]["min"], policy_dataset.meta.stats["action"]["max"]
    assert torch.all(chunk[..., 6:] >= torch.as_tensor(low[6:]) - 1e-4)  # hand: DDPM clipped to range
    assert torch.all(chunk[..., 6:] <= torch.as_tensor(high[6:]) + 1e-4)


def test_pi05_prompt_carries_the_tokenized_state(vla_assets, policy_dataset):
    from tests.policy.factories import vla_overrides

    policy = small_policy(**vla_overrides("pi05", vla_assets))
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=policy_dataset.meta.stats)
    frame = policy_dataset[0]
    observation = {k: v[None] for k, v in frame.items() if k.startswith("observation.")}
    tokens = pre({**observation, "task": [frame["task"]]})["observation.language.tokens"][0]
    from transformers import AutoTokenizer

    text = AutoTokenizer.from_pretrained(vla_assets["tokenizer"]).decode(tokens, skip_special_tokens=True)
    assert text.startswith("task : ") and "state :" in text and "action :" in text
    state_bins = text.split("state :")[1].split(";")[0].split()
    assert len(state_bins) == 12 and all(0 <= int(b) <= 255 for b in state_bins)
