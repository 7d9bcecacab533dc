"""Writing contract frames as LeRobotDataset v3, one finished dataset per source episode, then merged.

Why parts: LeRobot's writer keeps a parquet file open across episodes and its footer is only written at
`finalize()`, so a hard kill (SIGKILL, power loss) leaves a dataset that does not load and cannot be
resumed. Each source episode is therefore written as its own small, finalized LeRobotDataset (a "part",
marked done only after `finalize()`), and the parts are merged in source order with LeRobot's own
`aggregate_datasets` once all exist. A killed conversion loses at most the episode in flight; a resumed one
merges the same parts in the same order, so it equals an uninterrupted run; workers write parts in
parallel (render + encode) and the result does not depend on their number.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from lerobot_index.converters.problems import EpisodeError

from lerobot_index.envs.actions import action_names, state_names
from lerobot_index.features import HAND_DIMS, HAND_HISTORY_KEY, HAND_HISTORY_STEPS
from lerobot_index.intent import HandModel

IMAGE_PREFIX = "observation.images."
DONE_FILE = "index_part_done.json"
DATASET_DIRS = ("data", "meta", "videos")


def hand_history(hand_q: np.ndarray, steps: int = HAND_HISTORY_STEPS) -> np.ndarray:
    """(T, 6) measured hand joints -> (T, 6·steps): t-2, t-1, t (oldest first), edge-padded at the start,
    exactly as the env wrapper builds `hand_history` at evaluation."""
    padded = np.concatenate([np.repeat(hand_q[:1], steps - 1, axis=0), hand_q])
    return np.concatenate([padded[i : i + len(hand_q)] for i in range(steps)], axis=1).astype(np.float32)


def contract_features(
    hand: HandModel,
    image_shapes: dict[str, tuple[int, int, int]],
    use_videos: bool = True,
    env_state_names: list[str] | None = None,
) -> dict:
    """The data contract's features (design §3) as the parts are written, names with units; cameras as
    videos or as PNG frames; `observation.environment_state` when its value names are given. γ and the
    aperture are added to the merged dataset (`annotate.py`)."""
    joints = [f"{j}_rad" for j in hand.joint_names]
    features = {
        f"{IMAGE_PREFIX}{role}": {
            "dtype": "video" if use_videos else "image",
            "shape": tuple(shape),
            "names": ["height", "width", "channels"],
        }
        for role, shape in image_shapes.items()
    }
    features |= {
        OBS_STATE: {"dtype": "float32", "shape": (12,), "names": state_names(hand)},
        HAND_HISTORY_KEY: {
            "dtype": "float32",
            "shape": (HAND_DIMS * HAND_HISTORY_STEPS,),
            "names": [
                f"{j}_t{-k}" if k else f"{j}_t" for k in range(HAND_HISTORY_STEPS - 1, -1, -1) for j in joints
            ],
        },
        ACTION: {"dtype": "float32", "shape": (12,), "names": action_names(hand)},
    }
    if env_state_names:
        features[OBS_ENV_STATE] = {
            "dtype": "float32",
            "shape": (len(env_state_names),),
            "names": list(env_state_names),
        }
    return features


def write_part(
    part_dir: Path,
    repo_id: str,
    fps: int,
    features: dict,
    robot_type: str,
    task: str,
    numeric: dict[str, np.ndarray],
    frames: Iterable[dict[str, np.ndarray]],
    on_frame=None,
) -> dict:
    """One episode as a finalized LeRobotDataset at `part_dir`, then marked done; returns its summary.

    `numeric`: per-step arrays keyed by feature; `frames`: per-step {role: HWC uint8}. An all-black or
    constant camera stream is an EpisodeError (a broken renderer must not pass for data).
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if part_dir.exists():  # an interrupted part: ours, never finished
        shutil.rmtree(part_dir)
    length = len(numeric[OBS_STATE])
    ds = LeRobotDataset.create(
        repo_id,
        fps=fps,
        features=features,
        root=part_dir,
        robot_type=robot_type,
        use_videos=any(f["dtype"] == "video" for f in features.values()),
        streaming_encoding=True,
        # LeRobot's streaming encoder is made for live capture and drops a frame when its queue is full;
        # conversion must keep every frame, so a full queue waits for the encoder instead.
        encoder_drop_on_full=False,
        video_backend="pyav",  # torchcodec needs system FFmpeg; asking for it logs a traceback per part
        encoder_threads=1,
    )
    lo = {}
    hi = {}
    count = 0
    try:
        for t, images in enumerate(_exactly(frames, length)):
            frame = {key: np.asarray(values[t]) for key, values in numeric.items()}
            for role, image in images.items():
                frame[f"{IMAGE_PREFIX}{role}"] = image
                lo[role] = min(lo.get(role, 255), int(image.min()))
                hi[role] = max(hi.get(role, 0), int(image.max()))
            frame["task"] = task
            ds.add_frame(frame)
            count += 1
            if on_frame is not None:
                on_frame()
        flat = [role for role in hi if hi[role] == lo[role]]
        if flat:
            raise EpisodeError(
                "images", f"camera stream {flat} is constant (value {hi[flat[0]]}): the renderer is broken"
            )
        ds.save_episode()
    except BaseException:
        ds.clear_episode_buffer()
        ds.finalize()
        shutil.rmtree(part_dir, ignore_errors=True)
        raise
    ds.finalize()
    summary = {"frames": count, "task": task, "image_range": {r: [lo[r], hi[r]] for r in hi}}
    (part_dir / DONE_FILE).write_text(json.dumps(summary))
    return summary


def _exactly(frames: Iterable[dict], length: int) -> Iterator[dict]:
    n = 0
    for frame in frames:
        if n == length:
            break
        n += 1
        yield frame
    if n != length:
        raise EpisodeError("images", f"{n} frames for {length} steps")


def part_done(part_dir: Path) -> dict | None:
    done = part_dir / DONE_FILE
    return json.loads(done.read_text()) if done.is_file() else None


def merge_parts(parts: list[Path], repo_id: str, merged_root: Path) -> None:
    """LeRobot's `aggregate_datasets` over the parts, in order, into a fresh `merged_root`.

    With PNG frames each part keeps its own parquet file: packing them into shards re-reads and re-embeds
    the growing shard's images at every append, quadratic in the episodes (the demo's 30-episode conversion
    took 309 s packed, 227 s unpacked)."""
    from lerobot.datasets.aggregate import aggregate_datasets

    if merged_root.exists():  # a merge that was interrupted: ours, redo it
        shutil.rmtree(merged_root)
    features = json.loads((parts[0] / "meta" / "info.json").read_text())["features"]
    has_images = any(f["dtype"] == "image" for f in features.values())
    aggregate_datasets(
        repo_ids=[repo_id] * len(parts),
        aggr_repo_id=repo_id,
        roots=parts,
        aggr_root=merged_root,
        concatenate_data=not has_images,
    )


def install_dataset(merged_root: Path, root: Path, trash: Path) -> None:
    """Move the merged dataset's folders into `root`, replacing only folders an earlier, interrupted run of
    this conversion put there (the caller checks that); nothing else in `root` is touched."""
    trash.mkdir(parents=True, exist_ok=True)
    for name in DATASET_DIRS:
        if (root / name).exists():
            (root / name).rename(trash / f"{name}-{len(list(trash.iterdir()))}")
    for name in DATASET_DIRS:
        if (merged_root / name).exists():
            (merged_root / name).rename(root / name)
    shutil.rmtree(trash, ignore_errors=True)
