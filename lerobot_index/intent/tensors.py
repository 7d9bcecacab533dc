"""numpy-or-torch in, same kind out: the small conversion layer every intent function shares."""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch

ArrayLike = np.ndarray | torch.Tensor
Kind = tuple[Literal["numpy", "torch"], np.dtype | None]


def to_torch(x: ArrayLike) -> tuple[torch.Tensor, Kind]:
    """Tensor view of `x` plus what to convert back to. numpy floats are computed in float64."""
    if isinstance(x, torch.Tensor):
        t = x if x.is_floating_point() else x.to(torch.get_default_dtype())
        return t, ("torch", None)
    arr = np.asarray(x)
    out_dtype = arr.dtype if np.issubdtype(arr.dtype, np.floating) else np.dtype(np.float64)
    return torch.from_numpy(arr.astype(np.float64, copy=False)), ("numpy", out_dtype)


def from_torch(t: torch.Tensor, kind: Kind) -> ArrayLike:
    if kind[0] == "torch":
        return t
    return t.detach().cpu().numpy().astype(kind[1], copy=False)


def check_last_dim(x: ArrayLike, n: int, what: str) -> None:
    """ValueError if `x` does not end in `n` or holds NaN/Inf, naming `what` was expected."""
    shape = tuple(x.shape) if hasattr(x, "shape") else np.shape(x)
    if len(shape) == 0 or shape[-1] != n:
        raise ValueError(f"expected {what} with shape (..., {n}); got shape {shape}")
    finite = (
        torch.isfinite(x).all().item() if isinstance(x, torch.Tensor) else np.isfinite(np.asarray(x)).all()
    )
    if not finite:
        raise ValueError(f"{what} contain NaN or Inf")
