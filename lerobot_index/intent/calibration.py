"""Per-task γ calibration of one embodiment, and its home in a dataset: the `index.gamma` feature's entry
in `meta/info.json` (`features["index.gamma"]["info"]["index.calibration"]`).

The calibration defines that column, so it lives with it: LeRobot's dataset tools (`lerobot-edit-dataset`:
delete episodes, split, merge, ...) copy a feature's entry with the feature, where a file of ours in `meta/`
would be dropped. The same numbers live in the γ processor step's saved state, so a checkpoint carries them
too.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_index.intent.bounds import DEFAULT_HIGH_PERCENTILE, DEFAULT_LOW_PERCENTILE, IntentBounds

GAMMA_KEY = "index.gamma"
"""Dataset feature: γ of the frame's commanded hand pose, (1,) float32."""
APERTURE_KEY = "index.aperture"
"""Dataset feature: the commanded hand pose's virtual aperture in metres, (1,) float32."""
CALIBRATION_INFO_KEY = "index.calibration"
"""Key of the calibration in the `index.gamma` feature's `info` (meta/info.json)."""
ALL_TASKS = "*"
"""Key of the bounds pooled over every task: the fallback for a task the calibration has not seen."""


def bounds_key(task: str, known) -> str:
    """Which of the `known` task keys holds `task`'s bounds: its own, else the pooled `ALL_TASKS`."""
    if task in known:
        return task
    if ALL_TASKS in known:
        return ALL_TASKS
    raise KeyError(f"no γ bounds for task {task!r}; calibrated tasks: {sorted(known)}")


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
        return self.bounds[bounds_key(task, self.bounds)]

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
        """Percentile bounds per task, plus pooled `"*"` bounds, from the commanded-hand apertures. A task
        whose hand (nearly) never moves has no range of its own and takes the pooled bounds; a dataset whose
        hand never moves at all cannot be calibrated (ValueError)."""
        pooled = np.concatenate([np.ravel(d) for d in apertures_by_task.values()])
        try:
            bounds = {ALL_TASKS: IntentBounds.from_apertures(pooled, low_percentile, high_percentile)}
        except ValueError as err:
            raise ValueError(
                f"γ cannot be calibrated: the commanded hand aperture of the {source} spans no range "
                f"between its p{low_percentile:g} and p{high_percentile:g} ({err}); give explicit bounds"
            ) from err
        pooled_for = []
        for task, d in apertures_by_task.items():
            try:
                bounds[task] = IntentBounds.from_apertures(d, low_percentile, high_percentile)
            except ValueError:  # degenerate: the hand held still in this task's frames
                bounds[task] = bounds[ALL_TASKS]
                pooled_for.append(task)
        bounds[ALL_TASKS] = bounds.pop(ALL_TASKS)  # last, as the fallback entry
        method = (
            f"percentiles: d_min = p{low_percentile:g}, d_max = p{high_percentile:g} of the {aperture} "
            f"virtual aperture of the commanded hand pose over all frames of each task's {source}"
        )
        extra = {"frames_per_task": {task: int(np.size(d)) for task, d in apertures_by_task.items()}}
        if pooled_for:
            extra["pooled_bounds_for"] = pooled_for  # the hand held still: no range of their own
        return cls(hand, embodiment, bounds, method, hand_slice, aperture, extra)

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

    def feature_info(self) -> dict:
        """The `info` entry of the `index.gamma` feature that carries this calibration."""
        return {CALIBRATION_INFO_KEY: self.to_dict()}

    @classmethod
    def from_features(cls, features: Mapping[str, dict], dataset: str) -> IntentCalibration | None:
        """The calibration of a dataset's γ column from its features (`meta/info.json`); None when the
        dataset has no `index.gamma`. A γ column without its calibration is an error: γ's meaning is lost."""
        if GAMMA_KEY not in features:
            return None
        data = (features[GAMMA_KEY].get("info") or {}).get(CALIBRATION_INFO_KEY)
        if data is None:
            raise ValueError(
                f"{dataset}: field '{GAMMA_KEY}' has no γ calibration (meta/info.json, "
                f"features['{GAMMA_KEY}']['info']['{CALIBRATION_INFO_KEY}']); re-annotate the dataset with "
                "`lerobot-index annotate` to write it"
            )
        try:
            return cls.from_dict(data)
        except (KeyError, ValueError, TypeError) as err:
            raise ValueError(f"{dataset}: field '{GAMMA_KEY}': invalid γ calibration ({err})") from err

    @classmethod
    def load(cls, dataset_root: str | Path) -> IntentCalibration:
        """The calibration of the dataset at `dataset_root` (its `meta/info.json`)."""
        path = Path(dataset_root) / "meta" / "info.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path} not found: {dataset_root} is not a LeRobotDataset")
        calibration = cls.from_features(json.loads(path.read_text())["features"], str(dataset_root))
        if calibration is None:
            raise ValueError(
                f"{dataset_root}: the dataset has no '{GAMMA_KEY}' column; annotate it with "
                "`lerobot-index annotate`"
            )
        return calibration
