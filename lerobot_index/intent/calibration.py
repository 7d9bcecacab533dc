"""Per-task γ calibration of one embodiment, and its home in a dataset: `meta/index_intent.json`.

The same numbers live in the γ processor step's saved state, so a checkpoint carries them too.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_index.intent.bounds import DEFAULT_HIGH_PERCENTILE, DEFAULT_LOW_PERCENTILE, IntentBounds

INTENT_META_FILE = "meta/index_intent.json"
ALL_TASKS = "*"
"""Key of the bounds pooled over every task: the fallback for a task the calibration has not seen."""


@dataclass
class IntentCalibration:
    """Hand model, embodiment and per-task aperture bounds, with how they were obtained."""

    hand: str
    """Hand model id (see `lerobot_index.intent.list_hand_models()`)."""
    embodiment: str
    """Embodiment id, e.g. "gr1_fdh6": bounds are per (embodiment, task)."""
    bounds: dict[str, IntentBounds]
    """Task string -> bounds; `"*"` holds bounds pooled over all tasks."""
    method: str
    """How the bounds were obtained, in words (percentiles over which data, or explicit references)."""
    hand_slice: tuple[int, int] = (6, 12)
    """Where the 6 hand joint targets sit in the dataset's `action`."""
    aperture: str = "unsigned"
    """Which aperture the bounds are in: "unsigned" (the paper's d_v) or "signed" (see HandModel.aperture)."""
    extra: dict = field(default_factory=dict)
    """Free-form provenance (episode counts, source files, ...)."""

    def bounds_for(self, task: str) -> IntentBounds:
        if task in self.bounds:
            return self.bounds[task]
        if ALL_TASKS in self.bounds:
            return self.bounds[ALL_TASKS]
        raise KeyError(f"no γ bounds for task {task!r}; calibrated tasks: {sorted(self.bounds)}")

    @classmethod
    def from_task_apertures(
        cls,
        hand: str,
        embodiment: str,
        apertures_by_task: Mapping[str, np.ndarray],
        low_percentile: float = DEFAULT_LOW_PERCENTILE,
        high_percentile: float = DEFAULT_HIGH_PERCENTILE,
        hand_slice: tuple[int, int] = (6, 12),
        source: str = "demonstrations",
        aperture: str = "unsigned",
    ) -> IntentCalibration:
        """Percentile bounds per task, plus pooled `"*"` bounds, from the commanded-hand apertures."""
        bounds = {
            task: IntentBounds.from_apertures(d, low_percentile, high_percentile)
            for task, d in apertures_by_task.items()
        }
        pooled = np.concatenate([np.ravel(d) for d in apertures_by_task.values()])
        bounds[ALL_TASKS] = IntentBounds.from_apertures(pooled, low_percentile, high_percentile)
        method = (
            f"percentiles: d_min = p{low_percentile:g}, d_max = p{high_percentile:g} of the {aperture} "
            f"virtual aperture of the commanded hand pose over all frames of each task's {source}"
        )
        counts = {task: int(np.size(d)) for task, d in apertures_by_task.items()}
        return cls(hand, embodiment, bounds, method, hand_slice, aperture, {"frames_per_task": counts})

    def to_dict(self) -> dict:
        return {
            "hand": self.hand,
            "embodiment": self.embodiment,
            "hand_slice": list(self.hand_slice),
            "aperture": self.aperture,
            "method": self.method,
            "bounds": {task: b.to_dict() for task, b in self.bounds.items()},
            "extra": self.extra,
        }

    @classmethod
    def from_dict(cls, data: dict) -> IntentCalibration:
        return cls(
            hand=data["hand"],
            embodiment=data["embodiment"],
            bounds={task: IntentBounds.from_dict(b) for task, b in data["bounds"].items()},
            method=data.get("method", ""),
            hand_slice=tuple(data.get("hand_slice", (6, 12))),
            aperture=data.get("aperture", "unsigned"),
            extra=data.get("extra", {}),
        )

    def save(self, dataset_root: str | Path) -> Path:
        path = Path(dataset_root) / INTENT_META_FILE
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return path

    @classmethod
    def load(cls, dataset_root: str | Path) -> IntentCalibration:
        path = Path(dataset_root) / INTENT_META_FILE
        if not path.is_file():
            raise FileNotFoundError(
                f"{path} not found: annotate the dataset (`lerobot-index annotate`) or pass bounds explicitly"
            )
        try:
            return cls.from_dict(json.loads(path.read_text()))
        except (KeyError, ValueError, TypeError) as err:
            raise ValueError(f"{path}: invalid γ calibration ({err})") from err
