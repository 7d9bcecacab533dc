"""The backbone interface: what Stage 1, Stage 2 and the baselines need from a context encoder.

A backbone does two jobs, as π0.5 does for the paper: it encodes the observation (cameras, proprio,
instruction) into context, and it hosts the Stage-1 action expert that predicts the flow velocity from
that context. Keeping both behind one interface lets `pi05` / `smolvla` (whose expert is woven into the
VLM's attention) drop in without touching the flow, the decoders or the policy.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass

from torch import Tensor, nn


@dataclass
class BackboneContext:
    tokens: Tensor
    """(B, N, D) context tokens the Stage-1 expert attends to."""
    z: Tensor
    """(B, D) pooled context: z_VLA of the paper (decoder condition, direct-projection input)."""


class IndexBackbone(nn.Module, ABC):
    dim: int
    """Width D of the context."""

    @abstractmethod
    def encode(self, batch: dict[str, Tensor]) -> BackboneContext:
        """Context of a (normalised) batch; reads cameras, `observation.state`, the hand history, `task`."""

    @abstractmethod
    def velocity(self, context: BackboneContext, x_t: Tensor, time: Tensor) -> Tensor:
        """Stage-1 expert: flow velocity (B, H, A) at x_t (B, H, A), flow time `time` (B,)."""

    @abstractmethod
    def encoder_parameters(self) -> list[nn.Parameter]:
        """The context encoder (the VLM for pi05): frozen during `freeze_backbone_steps`."""

    @abstractmethod
    def expert_parameters(self) -> list[nn.Parameter]:
        """The hosted Stage-1 expert."""

    @classmethod
    def language_steps(cls, config) -> list:
        """Preprocessor steps after the normaliser that turn `task` into the prompt the backbone reads
        (none: the batch's raw task string is enough)."""
        return []


BACKBONES = {
    "tiny": "lerobot_index.policy.backbones.tiny:TinyBackbone",
    "pi05": "lerobot_index.policy.backbones.pi05:Pi05Backbone",
    "smolvla": "lerobot_index.policy.backbones.smolvla:SmolVLABackbone",
}
"""Backbone name -> class, imported on first use (the VLAs pull in transformers)."""


def backbone_class(name: str) -> type[IndexBackbone]:
    if name not in BACKBONES:
        raise ValueError(f"backbone={name!r}; available: {sorted(BACKBONES)}")
    module, cls = BACKBONES[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_backbone(config, expert_dim: int) -> IndexBackbone:
    """The configured backbone; `expert_dim` = Stage-1 flow channels (0: no expert, direct projection)."""
    return backbone_class(config.backbone)(config, expert_dim)
