"""What the pretrained VLA backbones (`pi05`, `smolvla`) share: LeRobot's own model, used through its parts.

A LeRobot VLA policy (`PI05Policy`, `SmolVLAPolicy`) is built from an equivalent LeRobot config and kept
whole for its input helpers (image resizing, state padding), while only its inner flow model (`policy.model`)
joins InDex's module tree, as `vla`. Its two halves map onto the backbone interface:

- `encode`: the VLM prefix (camera tokens, language — and for SmolVLA a state token) is embedded and run
  once through the VLM with a KV cache: z_VLA is the pad-masked mean of the prefix's last hidden states,
  and the cache is the context the expert attends to.
- `velocity`: the VLA's own action expert (`denoise_step`: noisy chunk + flow time -> velocity) over that
  cache, on the chunk zero-padded to `max_action_dim` (32). A 7-D `[a_eef, s_γ]` chunk keeps the
  pretrained `action_in_proj` / `action_out_proj` shapes; channels past 7 are never read.

Prefix and expert in two passes equal the VLA's joint training forward (the prefix never attends to the
action tokens), and gradients reach the VLM through the cache; `tests/policy/test_vla_backbones.py` pins
the equality. Stage 2 samples Stage 1 over the same cache.

LoRA (`lora_rank > 0`): PEFT adapters are injected into the expert (default targets: its attention and MLP
projections and the action/time projections); every other expert weight stays frozen, while the VLM
follows InDex's own schedule (frozen for `freeze_backbone_steps`, then trained at `backbone_lr`). The
schedule never touches a weight an adapter wraps, so it cannot undo PEFT's freeze.
"""

from __future__ import annotations

import logging
from abc import abstractmethod
from dataclasses import dataclass
from typing import Any

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.common.vla_utils import pad_vector
from lerobot.utils.constants import ACTION, OBS_LANGUAGE_ATTENTION_MASK, OBS_LANGUAGE_TOKENS, OBS_STATE
from torch import Tensor, nn
from torch.utils.checkpoint import checkpoint

from lerobot_index.policy.backbones.base import BackboneContext, IndexBackbone

logger = logging.getLogger(__name__)
WEIGHTS_FILE = "model.safetensors"


@dataclass
class VLAContext(BackboneContext):
    pad_masks: Tensor
    """(B, P) valid prefix positions."""
    cache: Any
    """The prefix's KV cache (a transformers `DynamicCache`), the expert's context."""


def resolve_weights(name_or_path: str, revision: str | None = None) -> str:
    """`model.safetensors` of a LeRobot policy checkpoint: a local directory or a Hub id (downloaded once,
    then read from the Hugging Face cache, also with HF_HUB_OFFLINE=1) — one code path for both."""
    from transformers.utils import cached_file

    try:
        return cached_file(name_or_path, WEIGHTS_FILE, revision=revision)
    except OSError as err:
        raise FileNotFoundError(
            f"pretrained_backbone_path={name_or_path!r}: no {WEIGHTS_FILE} there (a local LeRobot "
            f"checkpoint directory, or a Hub id such as 'lerobot/pi05_base' that is downloaded or in the "
            f"Hugging Face cache): {err}"
        ) from err


def with_features(vla_config, config, action_dim: int):
    """`vla_config` (a LeRobot VLA config) given InDex's cameras and state and an `action_dim`-D chunk."""
    vla_config.input_features = {k: v for k, v in config.input_features.items() if k in config.image_features}
    vla_config.input_features[OBS_STATE] = config.input_features[OBS_STATE]
    vla_config.output_features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(action_dim,))}
    return vla_config


def expert_lora_targets(expert: str, projections: tuple[str, ...]) -> str:
    """PEFT regex (names inside `vla`) of an action expert's attention and MLP projections (the expert's
    module name `expert`) and of the VLA's action / time projection layers."""
    return (
        rf".*{expert}\..*\.(self_attn\.(q|k|v|o)_proj|mlp\.(gate|up|down)_proj)"
        rf"|(.*\.)?({'|'.join(projections)})"
    )


def prompt_tokenizer_step(tokenizer_name: str, max_length: int):
    """LeRobot's tokenizer step as the VLAs use it: right-padded to `max_length`."""
    from lerobot.processor import TokenizerProcessorStep

    return TokenizerProcessorStep(
        tokenizer_name=tokenizer_name, max_length=max_length, padding_side="right", padding="max_length"
    )


def pooled(hidden: Tensor, pad_masks: Tensor) -> Tensor:
    """Mean of the valid prefix positions' hidden states, in float32 (the decoders' dtype)."""
    weights = pad_masks.to(torch.float32)[..., None]
    return (hidden.to(torch.float32) * weights).sum(1) / weights.sum(1).clamp_min(1.0)


class VLABackbone(IndexBackbone):
    """A LeRobot VLA (prefix VLM + flow action expert) behind InDex's backbone interface."""

    encoder_prefix: str
    """Parameter-name prefix (inside `vla`) of the VLM: the part `freeze_backbone_steps` freezes."""
    default_lora_targets: str
    """Regex (PEFT `target_modules`, matched against names inside `vla`) of the expert's LoRA layers."""

    def __init__(self, config, expert_dim: int):
        super().__init__()
        self.expert_dim = expert_dim
        policy = self.build_policy(config, max(expert_dim, 1))
        # The LeRobot policy object is kept for its helpers only (outside the module tree): its weights are
        # `vla`, so state-dict keys read `model.backbone.vla.…`.
        self.__dict__["lerobot_policy"] = policy
        self.vla = policy.model
        self.max_action_dim = policy.config.max_action_dim
        if expert_dim > self.max_action_dim:
            raise ValueError(
                f"the Stage-1 chunk has {expert_dim} channels; the VLA expert holds at most "
                f"{self.max_action_dim} (max_action_dim)"
            )
        self.dim = self.hidden_size()
        self.gradient_checkpointing = config.gradient_checkpointing
        # Weights come from the backbone checkpoint only for a fresh InDex: a saved InDex policy already
        # holds them (from_pretrained fills them right after this constructor).
        if config.pretrained_backbone_path and not config.pretrained_path:
            self.load_pretrained(config.pretrained_backbone_path)
        if config.lora_rank > 0:
            self._inject_lora(config)

    # --- per-VLA parts --------------------------------------------------------------------------------
    @abstractmethod
    def build_policy(self, config, action_dim: int):
        """The LeRobot policy (random weights) whose `model` is the VLA, for an `action_dim`-D chunk."""

    @abstractmethod
    def hidden_size(self) -> int:
        """Width of the VLM's hidden states (z_VLA)."""

    @abstractmethod
    def prefix(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor]:
        """(embeddings (B, P, W), pad masks (B, P), attention-block masks (B, P)) of the VLM prefix."""

    @abstractmethod
    def prefill(self, embeddings: Tensor, pad_masks: Tensor, att_masks: Tensor) -> tuple[Tensor, Any]:
        """Run the prefix through the VLM: (last hidden states (B, P, W), KV cache)."""

    @abstractmethod
    def remap_state_dict(self, state: dict[str, Tensor]) -> dict[str, Tensor]:
        """A LeRobot checkpoint's state dict in the keys of `self.lerobot_policy`."""

    @staticmethod
    def language(batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        if OBS_LANGUAGE_TOKENS not in batch:
            raise KeyError(
                f"the VLA backbone needs `{OBS_LANGUAGE_TOKENS}` in the batch: build the preprocessor with "
                "make_index_pre_post_processors (its tokenizer step writes them)"
            )
        return batch[OBS_LANGUAGE_TOKENS], batch[OBS_LANGUAGE_ATTENTION_MASK]

    # --- the backbone interface -----------------------------------------------------------------------
    def _checkpointed(self, fn, *args):
        """`fn(*args)`, its activations recomputed in the backward pass when `gradient_checkpointing` is on.
        Whole passes are checkpointed here: LeRobot's per-layer switches turn the prefix's KV cache off
        (the VLM then returns none), which the two-pass design needs."""
        if self.gradient_checkpointing and self.training and torch.is_grad_enabled():
            return checkpoint(fn, *args, use_reentrant=False, preserve_rng_state=False)
        return fn(*args)

    def encode(self, batch: dict[str, Tensor]) -> VLAContext:
        embeddings, pad_masks, att_masks = self.prefix(batch)
        hidden, cache = self._checkpointed(self.prefill, embeddings, pad_masks, att_masks)
        return VLAContext(tokens=hidden, z=pooled(hidden, pad_masks), pad_masks=pad_masks, cache=cache)

    def velocity(self, context: BackboneContext, x_t: Tensor, time: Tensor) -> Tensor:
        if self.expert_dim == 0:
            raise RuntimeError("this backbone was built without a Stage-1 expert (direct projection)")
        padded = pad_vector(x_t.to(torch.float32), self.max_action_dim)

        def expert(x: Tensor, t: Tensor) -> Tensor:
            return self.vla.denoise_step(context.pad_masks, context.cache, x, t)

        v = self._checkpointed(expert, padded, time.float())
        return v[..., : x_t.shape[-1]].to(x_t.dtype)

    def _lora_owned(self) -> set[str]:
        """Names (inside `vla`) of the weights an adapter wraps: PEFT keeps them frozen."""
        return {name for name, _ in self.vla.named_parameters() if ".base_layer." in name}

    def encoder_parameters(self) -> list[nn.Parameter]:
        owned = self._lora_owned()
        return [
            p
            for name, p in self.vla.named_parameters()
            if name.startswith(self.encoder_prefix) and name not in owned
        ]

    def expert_parameters(self) -> list[nn.Parameter]:
        return [p for name, p in self.vla.named_parameters() if not name.startswith(self.encoder_prefix)]

    # --- weights and adapters -------------------------------------------------------------------------
    def load_pretrained(self, name_or_path: str) -> None:
        """Load a LeRobot checkpoint of this VLA (e.g. `lerobot/pi05_base`) into `vla`. LeRobot's own loaders
        fall back to random weights with a print on any failure; here a wrong or partial checkpoint is an
        error, and keys the VLA does not use are reported."""
        from safetensors.torch import load_file

        file = resolve_weights(name_or_path)
        policy = self.lerobot_policy
        state = self.remap_state_dict(load_file(file))
        try:
            missing, unexpected = policy.load_state_dict(state, strict=False)
        except RuntimeError as err:  # shapes differ: another VLA, variant or size
            raise ValueError(f"{file}: not a checkpoint of this {type(policy).__name__}: {err}") from err
        if missing:
            raise ValueError(
                f"{file}: {len(missing)} weights of the {type(policy).__name__} missing from the checkpoint "
                f"(first: {missing[:5]}); is it a checkpoint of this VLA and variant?"
            )
        if unexpected:
            logger.warning("%s: %d checkpoint keys unused (first: %s)", file, len(unexpected), unexpected[:5])
        logger.info("backbone weights: %s (%d tensors)", file, len(state))

    def _inject_lora(self, config) -> None:
        from peft import LoraConfig, inject_adapter_in_model

        targets = config.lora_target_modules or self.default_lora_targets
        lora = LoraConfig(r=config.lora_rank, lora_alpha=config.lora_alpha, target_modules=targets)
        # PEFT marks only the adapters of the module it is given as trainable; IndexPolicy re-opens the
        # VLM (`encoder_parameters`, which skips the weights the adapters wrap) for the freeze schedule.
        inject_adapter_in_model(lora, self.vla)
        if not self._lora_owned():
            raise ValueError(f"lora_target_modules={targets!r} matched no layer of the {config.backbone} VLA")
