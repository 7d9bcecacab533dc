"""`pi05`: LeRobot's π0.5 (PaliGemma 2B VLM + Gemma 300M action expert) as InDex's backbone.

The paper's best model. Stage 1 is π0.5's own flow-matching expert predicting `[a_eef, s_γ]`; the state
reaches the VLM as π0.5 expects it, as 256-bin tokens in the prompt (`Pi05PrepareStateTokenizerProcessorStep`
and the PaliGemma tokenizer, added to InDex's preprocessor by `Pi05Backbone.language_steps`), so the
state is normalised to [-1, 1] for this backbone.

`pi05_size="tiny"` builds a randomly initialised miniature (2-layer, 64-wide VLM and expert, a one-layer
32-wide SigLIP) through exactly the same classes and code paths, for offline tests and CPU smoke runs;
π0.5's sizes are fixed in LeRobot's code, so the miniature is substituted while the model is constructed.
"""

from __future__ import annotations

import torch
from lerobot.policies.common.vla_utils import make_att_2d_masks, prepare_attention_masks_4d
from torch import Tensor, nn

from lerobot_index.lerobot_api import (
    pi05_fix_state_dict_keys,
    pi05_model_sizes,
    pi05_preprocess_images,
    use_eager_attention,
)
from lerobot_index.policy.backbones.vla import (
    VLABackbone,
    expert_lora_targets,
    prompt_tokenizer_step,
    with_features,
)

DEFAULT_TOKENIZER = "google/paligemma-3b-pt-224"
DEFAULT_IMAGE_SIZE = 224
DEFAULT_TOKENIZER_MAX_LENGTH = 200
TINY_GEMMA = dict(width=64, depth=2, mlp_dim=128, num_heads=8, num_kv_heads=1, head_dim=8)
"""π0.5's attention reshapes assume 8 heads of `head_dim`, so the miniature keeps 8 heads."""
TINY_VOCAB = 1024
"""Token ids of the miniature (PaliGemma's 257k-entry table would be 2/3 of its weights)."""
TINY_SIGLIP = dict(hidden_size=32, num_hidden_layers=1, num_attention_heads=2, patch_size=16)


def pi05_config(config, action_dim: int):
    """The `PI05Config` equivalent to an InDex config: its cameras and state, an `action_dim`-D chunk."""
    from lerobot.policies.pi05.configuration_pi05 import PI05Config

    size = config.vla_image_size or DEFAULT_IMAGE_SIZE
    cfg = PI05Config(
        device=config.device,
        dtype=getattr(torch, config.vla_dtype),  # LeRobot 0.7 takes a torch.dtype
        chunk_size=config.horizon,
        n_action_steps=config.n_action_steps,
        image_resolution=(size, size),
        tokenizer_max_length=config.tokenizer_max_length or DEFAULT_TOKENIZER_MAX_LENGTH,
        num_inference_steps=config.num_flow_steps,
        push_to_hub=False,
    )
    return with_features(cfg, config, action_dim)


class Pi05Backbone(VLABackbone):
    encoder_prefix = "paligemma_with_expert.paligemma."
    default_lora_targets = expert_lora_targets(
        "gemma_expert", ("action_in_proj", "action_out_proj", "time_mlp_in", "time_mlp_out")
    )

    def build_policy(self, config, action_dim: int):
        from lerobot.policies.pi05.modeling_pi05 import PI05Policy

        cfg = pi05_config(config, action_dim)
        if config.pi05_size == "full":
            return PI05Policy(cfg)
        with pi05_model_sizes(TINY_GEMMA, TINY_SIGLIP):
            policy = PI05Policy(cfg)
        # PaliGemma's projector is hard-wired to 2048 wide (the 2B VLM); the miniature's VLM is 64 wide.
        vlm = policy.model.paligemma_with_expert.paligemma
        device = vlm.model.multi_modal_projector.linear.weight.device  # kept float32, like the vision tower
        projector = nn.Linear(TINY_SIGLIP["hidden_size"], TINY_GEMMA["width"], device=device)
        vlm.model.multi_modal_projector.linear = projector
        # The smaller token tables keep the dtype of the ones they replace (bf16 under vla_dtype=bfloat16).
        dtype = vlm.model.language_model.embed_tokens.weight.dtype
        width = TINY_GEMMA["width"]
        vlm.model.language_model.embed_tokens = nn.Embedding(TINY_VOCAB, width, device=device, dtype=dtype)
        vlm.lm_head = nn.Linear(width, TINY_VOCAB, bias=False, device=device, dtype=dtype)
        expert = policy.model.paligemma_with_expert.gemma_expert
        expert.lm_head = nn.Linear(width, TINY_VOCAB, bias=False, device=device, dtype=dtype)
        return policy

    @classmethod
    def language_steps(cls, config) -> list:
        """The state into the prompt (π0.5's step), then the PaliGemma tokenizer."""
        from lerobot.policies.pi05.processor_pi05 import Pi05PrepareStateTokenizerProcessorStep

        return [
            Pi05PrepareStateTokenizerProcessorStep(),
            prompt_tokenizer_step(
                config.tokenizer_name or DEFAULT_TOKENIZER,
                config.tokenizer_max_length or DEFAULT_TOKENIZER_MAX_LENGTH,
            ),
        ]

    def hidden_size(self) -> int:
        return self.vla.paligemma_with_expert.paligemma.config.text_config.hidden_size

    def prefix(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor]:
        images, image_masks = pi05_preprocess_images(self.lerobot_policy, batch)
        tokens, token_masks = self.language(batch)
        embeddings, pad_masks, att_masks = self.vla.embed_prefix(images, image_masks, tokens, token_masks)
        return embeddings.to(self._vlm_dtype()), pad_masks, att_masks

    def _vlm_dtype(self) -> torch.dtype:
        return self.vla.paligemma_with_expert.paligemma.model.language_model.layers[
            0
        ].self_attn.q_proj.weight.dtype

    def prefill(self, embeddings: Tensor, pad_masks: Tensor, att_masks: Tensor):
        pw = self.vla.paligemma_with_expert
        # As PI05Pytorch.sample_actions: eager attention for the cached prefix (the expert reads the cache).
        use_eager_attention(pw.paligemma.model.language_model)
        masks_4d = prepare_attention_masks_4d(make_att_2d_masks(pad_masks, att_masks))
        (hidden, _), cache = pw.forward(
            attention_mask=masks_4d,
            position_ids=torch.cumsum(pad_masks, dim=1) - 1,
            past_key_values=None,
            inputs_embeds=[embeddings, None],
            use_cache=True,
        )
        return hidden, cache

    def remap_state_dict(self, state: dict[str, Tensor]) -> dict[str, Tensor]:
        # PI05Policy.from_pretrained's own remapping (openpi key fixes, then the `model.` prefix).
        fixed = pi05_fix_state_dict_keys(self.lerobot_policy, state)
        return {k if k.startswith("model.") else f"model.{k}": v for k, v in fixed.items()}
