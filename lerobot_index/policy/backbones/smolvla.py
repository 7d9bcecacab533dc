"""`smolvla`: LeRobot's SmolVLA (a SmolVLM2 VLM interleaved with a smaller action expert) as InDex's
backbone — the laptop-sized VLA. Stage 1 is SmolVLA's own flow expert predicting `[a_eef, s_γ]`; the state
enters the prefix through SmolVLA's `state_proj` token, the instruction through the VLM's tokenizer
(`SmolVLABackbone.language_steps`).

The VLM's architecture and processor come from `vlm_model_name` (a Hub id or a local directory, see
`miniature.save_smolvlm` for an offline miniature, `standins.save_smolvlm` for an offline one at
SmolVLM2-500M's real dimensions); its weights from `pretrained_backbone_path` (`lerobot/smolvla_base`).
"""

from __future__ import annotations

import torch
from lerobot.policies.common.vla_utils import make_att_2d_masks
from torch import Tensor

from lerobot_index.policy.backbones.vla import (
    VLABackbone,
    expert_lora_targets,
    prompt_tokenizer_step,
    with_features,
)

DEFAULT_IMAGE_SIZE = 512
DEFAULT_TOKENIZER_MAX_LENGTH = 48


def smolvla_config(config, action_dim: int):
    """The `SmolVLAConfig` equivalent to an InDex config: its cameras and state, an `action_dim`-D chunk.
    The VLM is neither frozen nor put in eval mode by SmolVLA itself: InDex's schedule decides."""
    from lerobot.policies.smolvla.configuration_smolvla import SmolVLAConfig

    size = config.vla_image_size or DEFAULT_IMAGE_SIZE
    cfg = SmolVLAConfig(
        device=config.device,
        chunk_size=config.horizon,
        n_action_steps=config.n_action_steps,
        resize_imgs_with_padding=(size, size),
        tokenizer_max_length=config.tokenizer_max_length or DEFAULT_TOKENIZER_MAX_LENGTH,
        num_steps=config.num_flow_steps,
        vlm_model_name=config.vlm_model_name,
        load_vlm_weights=False,  # weights come from pretrained_backbone_path (a SmolVLA checkpoint)
        num_vlm_layers=config.smolvla_vlm_layers,
        freeze_vision_encoder=False,
        train_expert_only=False,
        push_to_hub=False,
    )
    return with_features(cfg, config, action_dim)


class SmolVLABackbone(VLABackbone):
    encoder_prefix = "vlm_with_expert.vlm."
    default_lora_targets = expert_lora_targets(
        "lm_expert", ("action_in_proj", "action_out_proj", "action_time_mlp_in", "action_time_mlp_out")
    )

    def build_policy(self, config, action_dim: int):
        from lerobot.policies.smolvla.modeling_smolvla import SmolVLAPolicy

        policy = SmolVLAPolicy(smolvla_config(config, action_dim))
        if config.vla_dtype == "bfloat16":  # as SmolVLA loads its VLM; the expert stays float32
            policy.model.vlm_with_expert.vlm.to(torch.bfloat16)
        return policy

    @classmethod
    def language_steps(cls, config) -> list:
        """SmolVLA's newline-terminated task, then its VLM's tokenizer."""
        from lerobot.processor import NewLineTaskProcessorStep

        return [
            NewLineTaskProcessorStep(),
            prompt_tokenizer_step(
                config.tokenizer_name or config.vlm_model_name,
                config.tokenizer_max_length or DEFAULT_TOKENIZER_MAX_LENGTH,
            ),
        ]

    def hidden_size(self) -> int:
        return self.vla.vlm_with_expert.config.text_config.hidden_size

    def prefix(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor]:
        policy = self.lerobot_policy
        images, image_masks = policy.prepare_images(batch)
        tokens, token_masks = self.language(batch)
        state = policy.prepare_state(batch)
        return self.vla.embed_prefix(images, image_masks, tokens, token_masks, state=state)

    def prefill(self, embeddings: Tensor, pad_masks: Tensor, att_masks: Tensor):
        (hidden, _), cache = self.vla.vlm_with_expert.forward(
            attention_mask=make_att_2d_masks(pad_masks, att_masks),
            position_ids=torch.cumsum(pad_masks, dim=1) - 1,
            past_key_values=None,
            inputs_embeds=[embeddings, None],
            use_cache=True,
        )
        return hidden, cache

    def remap_state_dict(self, state: dict[str, Tensor]) -> dict[str, Tensor]:
        return state  # SmolVLA checkpoints are saved in SmolVLAPolicy's own keys
