"""Annotate an existing LeRobotDataset of a dexterous hand with γ: `index.gamma`, `index.aperture`.

The source dataset is never modified: LeRobot's `dataset_tools.modify_features` writes a copy (videos are
copied unchanged) and `recompute_stats` gives the new columns their stats. The calibration is stored with
the `index.gamma` feature in the copy's `meta/info.json`, where LeRobot's dataset tools keep it. γ is
computed from the frame's own commanded hand pose, `action[..., hand_slice]`, exactly as the policy's γ
processor computes its training targets. `lerobot-index convert` ends with this step too, so a converted
dataset and the same dataset annotated again hold the same columns.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lerobot_index.intent import (
    ALL_TASKS,
    APERTURE_KEY,
    GAMMA_KEY,
    IntentBounds,
    IntentCalibration,
    get_hand_model,
)
from lerobot_index.intent.bounds import DEFAULT_HIGH_PERCENTILE, DEFAULT_LOW_PERCENTILE

HAND_UNITS = ("rad", "normalized")
_CHUNK = 8192

logger = logging.getLogger(__name__)


@dataclass
class AnnotationResult:
    root: Path
    calibration: IntentCalibration
    gamma: np.ndarray
    aperture: np.ndarray


def hand_joints_from_actions(
    actions: np.ndarray, hand: str, hand_slice: tuple[int, int], units: str
) -> np.ndarray:
    """The 6 hand joint targets in radians from a dataset's actions (robosuite's [-1, 1] scaling or rad)."""
    lo, hi = hand_slice
    if hi - lo != 6:
        raise ValueError(f"hand_slice {hand_slice} must span the 6 actuated hand joints")
    if actions.ndim != 2 or actions.shape[1] < hi:
        raise ValueError(f"action has shape {actions.shape}; hand slice {hand_slice} does not fit")
    q = actions[:, lo:hi].astype(np.float64)
    if units == "normalized":
        return get_hand_model(hand).normalized_to_joints(q)
    if units != "rad":
        raise ValueError(f"hand units must be one of {HAND_UNITS}; got {units!r}")
    return q


def commanded_apertures(
    q: np.ndarray, hand: str, kind: str = "unsigned", progress: bool = True
) -> np.ndarray:
    """Aperture of every row of hand joint targets (rad), in chunks, with a progress bar."""
    model = get_hand_model(hand)
    chunks = tqdm(range(0, len(q), _CHUNK), desc="aperture (FK)", disable=not progress)
    out = [model.aperture(q[i : i + _CHUNK], kind) for i in chunks]
    return np.concatenate(out) if out else np.zeros(0)


def annotate_dataset(
    repo_id: str,
    root: str | Path,
    output_dir: str | Path,
    output_repo_id: str | None = None,
    hand: str = "fdh6",
    hand_slice: tuple[int, int] = (6, 12),
    hand_units: str = "rad",
    aperture: str = "unsigned",
    embodiment: str | None = None,
    bounds: IntentBounds | Mapping[str, IntentBounds] | None = None,
    low_percentile: float = DEFAULT_LOW_PERCENTILE,
    high_percentile: float = DEFAULT_HIGH_PERCENTILE,
    progress: bool = True,
    provenance: dict | None = None,
) -> AnnotationResult:
    """Write a copy of the dataset at `output_dir` with `index.gamma` / `index.aperture` and its calibration.

    `aperture`: "unsigned" (the paper's d_v) or "signed" (monotone past the thumb; see HandModel.aperture).
    `bounds`: one `IntentBounds` for every task, a mapping task -> bounds (`"*"` for the rest), or None to
    calibrate each task from the data (d_min, d_max = the given percentiles of its commanded apertures).
    `provenance`: what the calibration records as its source (default: the source dataset's id and root).
    A dataset that already has γ gets it replaced in the copy (the source keeps its own).
    """
    from lerobot.datasets.dataset_tools import modify_features, recompute_stats
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root, output_dir = Path(root).resolve(), Path(output_dir).resolve()
    if output_dir == root or root in output_dir.parents:
        raise ValueError(
            f"output_dir {output_dir} must lie outside the source dataset {root}: it is never modified"
        )
    if output_dir.exists() and any(output_dir.iterdir()):
        raise FileExistsError(f"output_dir {output_dir} exists and is not empty")

    src = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    if "action" not in src.meta.features:
        raise ValueError(f"{root}: dataset has no 'action' feature to read hand joints from")
    table = src.hf_dataset.with_format("numpy")
    actions = np.asarray(table["action"], dtype=np.float64)
    task_index = np.asarray(table["task_index"]).astype(int)
    try:
        q = hand_joints_from_actions(actions, hand, hand_slice, hand_units)
    except ValueError as err:
        raise ValueError(f"{root}: field 'action': {err}") from err
    if not np.isfinite(q).all():
        bad = np.asarray(table["episode_index"])[~np.isfinite(q).all(axis=1)]
        raise ValueError(
            f"{root}: field 'action' holds NaN/Inf hand values in episodes {sorted(set(bad.tolist()))}"
        )

    apertures = commanded_apertures(q, hand, aperture, progress)
    task_names = {
        int(i): str(t) for t, i in zip(src.meta.tasks.index, src.meta.tasks["task_index"], strict=True)
    }
    per_task = {task_names[i]: apertures[task_index == i] for i in np.unique(task_index)}
    calibration = _calibrate(
        hand, embodiment or hand, hand_slice, per_task, bounds, low_percentile, high_percentile, aperture
    )
    calibration.extra.update(provenance or {"source_repo_id": repo_id, "source_root": str(root)})
    calibration.extra["hand_units"] = hand_units

    gamma = np.empty_like(apertures)
    for i in np.unique(task_index):
        mask = task_index == i
        gamma[mask] = calibration.bounds_for(task_names[i]).gamma(apertures[mask])

    existing = [k for k in (GAMMA_KEY, APERTURE_KEY) if k in src.meta.features]
    output_repo_id = output_repo_id or f"{repo_id}_intent"
    stripped_dir = output_dir.with_name(f".{output_dir.name}.without_gamma")
    if existing:
        # LeRobot's modify_features refuses to add a feature the dataset has, even one it removes in the
        # same call: remove the old columns into a scratch copy first, then add the new ones from it.
        logger.info("replacing the existing %s in the copy (the source keeps them)", existing)
        shutil.rmtree(stripped_dir, ignore_errors=True)
        src = modify_features(src, remove_features=existing, output_dir=stripped_dir, repo_id=output_repo_id)
    try:
        new = modify_features(
            src,
            add_features={
                GAMMA_KEY: (
                    gamma[:, None].astype(np.float32),
                    {
                        "dtype": "float32",
                        "shape": (1,),
                        "names": ["gamma"],
                        "info": calibration.feature_info(),
                    },
                ),
                APERTURE_KEY: (
                    apertures[:, None].astype(np.float32),
                    {"dtype": "float32", "shape": (1,), "names": ["aperture_m"]},
                ),
            },
            output_dir=output_dir,
            repo_id=output_repo_id,
        )
    finally:
        shutil.rmtree(stripped_dir, ignore_errors=True)
    recompute_stats(new)
    return AnnotationResult(output_dir, calibration, gamma, apertures)


def _calibrate(
    hand: str,
    embodiment: str,
    hand_slice: tuple[int, int],
    apertures_by_task: Mapping[str, np.ndarray],
    bounds: IntentBounds | Mapping[str, IntentBounds] | None,
    low_percentile: float,
    high_percentile: float,
    aperture: str = "unsigned",
) -> IntentCalibration:
    if bounds is None:
        return IntentCalibration.from_task_apertures(
            hand,
            embodiment,
            apertures_by_task,
            low_percentile,
            high_percentile,
            hand_slice,
            source="dataset frames",
            aperture=aperture,
        )
    table = {ALL_TASKS: bounds} if isinstance(bounds, IntentBounds) else dict(bounds)
    missing = [t for t in apertures_by_task if t not in table and ALL_TASKS not in table]
    if missing:
        raise ValueError(f"explicit γ bounds miss tasks {missing} (give them, or '*' for all)")
    return IntentCalibration(
        hand, embodiment, table, "explicit bounds given by the user", hand_slice, aperture
    )
