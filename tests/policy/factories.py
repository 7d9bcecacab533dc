"""Small InDex configs, policies and batches on the robosuite_dex features (no dataset needed)."""

from __future__ import annotations

import copy

import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_index.configuration_index import IndexConfig
from lerobot_index.intent.processor import INDEX_GAMMA_TARGET

IMAGE = 32
SMALL = {
    "dim_model": 32,
    "expert_ff_dim": 64,
    "expert_layers": 1,
    "vision_channels": (8, 16),
    "spatial_keypoints": 8,
    "image_size": IMAGE,
    "decoder_down_dims": (16, 32),
    "decoder_step_embed_dim": 16,
    "mlp_decoder_dims": (32, 64, 32),
    "projection_dims": (64, 64, 64),
    "num_flow_steps": 3,
    "num_inference_steps": 5,
}


def small_config(**overrides) -> IndexConfig:
    """A fast IndexConfig (tiny widths, few sampling steps) with the env's policy features."""
    config = IndexConfig(device="cpu", push_to_hub=False, **{**SMALL, **overrides})
    config.input_features = {
        "observation.images.global": PolicyFeature(FeatureType.VISUAL, (3, IMAGE, IMAGE)),
        "observation.images.wrist": PolicyFeature(FeatureType.VISUAL, (3, IMAGE, IMAGE)),
        "observation.state": PolicyFeature(FeatureType.STATE, (12,)),
        "observation.hand_history": PolicyFeature(FeatureType.STATE, (18,)),
    }
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (12,))}
    return config


def small_policy(seed: int = 0, **overrides):
    from lerobot_index.modeling_index import IndexPolicy

    torch.manual_seed(seed)
    return IndexPolicy(small_config(**overrides))


def observation(batch_size: int = 2, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {
        "observation.images.global": torch.rand(batch_size, 3, IMAGE, IMAGE, generator=g),
        "observation.images.wrist": torch.rand(batch_size, 3, IMAGE, IMAGE, generator=g),
        "observation.state": torch.randn(batch_size, 12, generator=g),
        "observation.hand_history": torch.randn(batch_size, 18, generator=g),
        "task": ["lift the red cube"] * batch_size,
    }


def training_batch(batch_size: int = 2, horizon: int = 8, seed: int = 0) -> dict:
    """A normalised training batch as the preprocessor hands it to forward()."""
    g = torch.Generator().manual_seed(seed + 1)
    batch = observation(batch_size, seed)
    batch["action"] = torch.rand(batch_size, horizon, 12, generator=g) * 2 - 1
    batch["action_is_pad"] = torch.zeros(batch_size, horizon, dtype=torch.bool)
    batch[INDEX_GAMMA_TARGET] = torch.rand(batch_size, horizon, generator=g)
    return batch


def parameters_with_gradients(policy, batch: dict) -> set[str]:
    """Names of the parameters that one backward pass on `batch` gives a gradient."""
    policy.zero_grad(set_to_none=True)
    loss, _ = policy.forward(clone(batch))
    loss.backward()
    names = {name for name, p in policy.named_parameters() if p.grad is not None}
    policy.zero_grad(set_to_none=True)
    return names


def clone(batch: dict) -> dict:
    return {k: v.clone() if isinstance(v, torch.Tensor) else copy.deepcopy(v) for k, v in batch.items()}


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], torch.Tensor):
            assert torch.equal(a[k], b[k]), k
        else:
            assert a[k] == b[k], k


def vla_overrides(backbone: str, assets: dict) -> dict:
    """IndexConfig overrides of a miniature `pi05` / `smolvla` backbone (assets: `vla_assets` fixture)."""
    if backbone == "pi05":
        return {
            "backbone": "pi05",
            "pi05_size": "tiny",
            "vla_image_size": IMAGE,
            "tokenizer_name": str(assets["tokenizer"]),
            "tokenizer_max_length": 32,
        }
    return {
        "backbone": "smolvla",
        "vlm_model_name": str(assets["smolvlm"]),
        "smolvla_vlm_layers": 2,
        "vla_image_size": 64,
        "tokenizer_max_length": 16,
    }


def language(batch: dict, length: int = 16, seed: int = 0) -> dict:
    """`batch` with prompt tokens, as the tokenizer step would write them (random ids, some padding)."""
    g = torch.Generator().manual_seed(seed)
    size = len(batch["task"])
    mask = torch.arange(length)[None].expand(size, length) < torch.randint(
        4, length + 1, (size, 1), generator=g
    )
    batch = dict(batch)
    batch["observation.language.tokens"] = torch.randint(4, 200, (size, length), generator=g) * mask
    batch["observation.language.attention_mask"] = mask
    return batch
