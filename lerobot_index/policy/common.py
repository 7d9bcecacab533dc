"""Small tensor and module helpers shared by the policy parts."""

from __future__ import annotations

from itertools import pairwise

from torch import Tensor, nn


def masked_mean(values: Tensor, valid: Tensor | None) -> Tensor:
    """Mean of `values` (B, H, ...) over batch and chunk steps where `valid` (B, H) is True."""
    per_step = values.reshape(values.shape[0], values.shape[1], -1).mean(-1) if values.ndim > 2 else values
    if valid is None:
        return per_step.mean()
    weights = valid.to(per_step.dtype)
    return (per_step * weights).sum() / weights.sum().clamp_min(1.0)


def zero_padded(x: Tensor, valid: Tensor | None) -> Tensor:
    """`x` (B, H, D) with the padded chunk steps (past the episode end) set to 0. The models mix chunk steps
    (attention, convolutions), so a padded target left in place would leak into the valid steps' loss;
    zeroed, its value cannot matter, and the loss masks it out."""
    return x if valid is None else x * valid[..., None].to(x.dtype)


def mlp(sizes: list[int], activation: type[nn.Module] = nn.GELU) -> nn.Sequential:
    """Linear layers of the given widths with `activation` between them (none after the last)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(pairwise(sizes)):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(activation())
    return nn.Sequential(*layers)


def parameters_of(*modules: nn.Module | None) -> list[nn.Parameter]:
    return [p for m in modules if m is not None for p in m.parameters()]
