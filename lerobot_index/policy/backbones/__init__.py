"""Backbones behind one interface (`IndexBackbone`): `tiny` now, `pi05` / `smolvla` later."""

from lerobot_index.policy.backbones.base import BackboneContext, IndexBackbone, make_backbone

__all__ = ["BackboneContext", "IndexBackbone", "make_backbone"]
