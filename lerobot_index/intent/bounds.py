"""Aperture bounds and the grasp intent γ = clip((d_max - d_v) / (d_max - d_min), 0, 1).

`d_max` is the open reference (γ = 0) and `d_min` the *task's grasp pose* (γ = 1). For the FDH-6 and
Inspire hands the aperture is not monotonic in closure: it shrinks until thumb and fingertips meet (≈13 mm
and ≈26 mm, near half closure) and grows again as the fingers curl past the thumb (≈67 / 63 mm fully
closed). The joint-limit "closed" pose is therefore not a valid closed reference; the hand as it holds the
task's object is. From data, that is a low percentile of the aperture over the task's demonstrations, which
is right as long as the demonstrations close onto the object rather than past the turning point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from lerobot_index.errors import require
from lerobot_index.intent.tensors import ArrayLike, from_torch, to_torch

DEFAULT_LOW_PERCENTILE = 2.0
"""Percentile of a task's apertures taken as d_min (the grasp pose): robust to a few over-closed frames."""
DEFAULT_HIGH_PERCENTILE = 98.0
"""Percentile of a task's apertures taken as d_max (the open pre-shape): robust to reset transients."""


def check_percentiles(low: float, high: float, where: str) -> None:
    """Refuse percentile bounds out of order or outside [0, 100] (`UserError` naming `where`)."""
    require(
        0.0 <= low < high <= 100.0,
        f"γ percentiles {low:g} / {high:g} are not 0 <= low < high <= 100",
        where,
    )


def gamma_formula(d, d_min, d_max):
    """γ = clip((d_max - d) / (d_max - d_min), 0, 1) for a float or a tensor (bounds broadcast with `d`): the
    one place the formula is written."""
    if isinstance(d, torch.Tensor):
        return ((d_max - d) / (d_max - d_min)).clamp(0.0, 1.0)
    return min(max((d_max - d) / (d_max - d_min), 0.0), 1.0)


@dataclass(frozen=True)
class IntentBounds:
    """Calibration bounds of the virtual aperture, in metres, for one (embodiment, task)."""

    d_min: float
    """Aperture at the task's grasp pose (γ = 1)."""
    d_max: float
    """Aperture of the open hand (γ = 0)."""

    def __post_init__(self):
        if not (math.isfinite(self.d_min) and math.isfinite(self.d_max)):
            raise ValueError(f"IntentBounds must be finite; got d_min={self.d_min}, d_max={self.d_max}")
        if self.d_max <= self.d_min:
            raise ValueError(
                f"degenerate IntentBounds: d_max={self.d_max:.6f} m must exceed d_min={self.d_min:.6f} m"
            )

    def gamma(self, d: ArrayLike | float) -> ArrayLike | float:
        """γ for apertures `d` (m): 0 at d_max or wider, 1 at d_min or narrower, linear between."""
        if isinstance(d, (float, int)):
            return float(gamma_formula(float(d), self.d_min, self.d_max))
        t, kind = to_torch(d)
        if not torch.isfinite(t).all():
            raise ValueError("apertures contain NaN or Inf")
        return from_torch(gamma_formula(t, self.d_min, self.d_max), kind)

    @classmethod
    def from_apertures(
        cls,
        d: ArrayLike,
        low_percentile: float = DEFAULT_LOW_PERCENTILE,
        high_percentile: float = DEFAULT_HIGH_PERCENTILE,
    ) -> IntentBounds:
        """Bounds from the apertures of a task's demonstrations: (low, high) percentiles -> (d_min, d_max)."""
        arr = np.asarray(d.detach().cpu() if isinstance(d, torch.Tensor) else d, dtype=np.float64).ravel()
        if arr.size == 0:
            raise ValueError("cannot calibrate IntentBounds from an empty set of apertures")
        if not np.isfinite(arr).all():
            raise ValueError("apertures contain NaN or Inf")
        if not 0.0 <= low_percentile < high_percentile <= 100.0:
            raise ValueError(f"need 0 <= low < high <= 100; got low={low_percentile}, high={high_percentile}")
        lo, hi = np.percentile(arr, [low_percentile, high_percentile])
        return cls(d_min=float(lo), d_max=float(hi))

    @classmethod
    def from_references(cls, hand, open_q: ArrayLike, grasp_q: ArrayLike) -> IntentBounds:
        """Bounds from explicit joint references: the open hand and the task's grasp pose (6 joints, rad)."""
        return cls(
            d_min=float(hand.aperture(np.asarray(grasp_q))), d_max=float(hand.aperture(np.asarray(open_q)))
        )

    def to_dict(self) -> dict[str, float]:
        return {"d_min": self.d_min, "d_max": self.d_max}

    @classmethod
    def from_dict(cls, data: dict) -> IntentBounds:
        return cls(d_min=float(data["d_min"]), d_max=float(data["d_max"]))
