"""Backbones behind one interface (`IndexBackbone`): `tiny`, `pi05`, `smolvla`."""

from lerobot_index.policy.backbones.base import BackboneContext, IndexBackbone, make_backbone

__all__ = ["BackboneContext", "IndexBackbone", "make_backbone"]
