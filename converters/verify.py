"""Checking a finished conversion against its sources: rows per episode = decoded video frames = source
length, and no camera stream that is constant (all black) over an episode."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np


def decoded_frames(video: Path) -> tuple[np.ndarray, np.ndarray]:
    """(timestamps s, per-frame (min, max) pixel values) of every frame of a video file, decoded with PyAV."""
    import av

    times, ranges = [], []
    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        for frame in container.decode(stream):
            image = frame.to_ndarray(format="rgb24")
            times.append(float(frame.pts * frame.time_base))
            ranges.append((int(image.min()), int(image.max())))
    return np.asarray(times), np.asarray(ranges).reshape(-1, 2)


def verify_dataset(root: Path, repo_id: str, expected_lengths: list[int]) -> dict:
    """Per episode: parquet rows, decoded frames per camera, constant streams. Raises nothing: returns
    `{"ok": bool, "episodes": n, "errors": [...]}` so the report says what is wrong."""
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    errors: list[str] = []
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    ds = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    episode_index = np.asarray(ds.hf_dataset.with_format("numpy")["episode_index"])
    rows = np.bincount(episode_index, minlength=meta.total_episodes)
    if meta.total_episodes != len(expected_lengths):
        errors.append(f"{meta.total_episodes} episodes in the dataset, {len(expected_lengths)} converted")
    decoded: dict[tuple[str, Path], tuple[np.ndarray, np.ndarray]] = {}
    counts: dict[str, list[int]] = defaultdict(list)
    episodes = meta.episodes
    for ep in range(min(meta.total_episodes, len(expected_lengths))):
        record = episodes[ep]
        if rows[ep] != expected_lengths[ep] or record["length"] != expected_lengths[ep]:
            errors.append(
                f"episode {ep}: {rows[ep]} rows, metadata length {record['length']}, "
                f"source {expected_lengths[ep]}"
            )
        for key in meta.video_keys:
            path = root / meta.video_path.format(
                video_key=key,
                chunk_index=record[f"videos/{key}/chunk_index"],
                file_index=record[f"videos/{key}/file_index"],
            )
            if (key, path) not in decoded:
                decoded[(key, path)] = decoded_frames(path)
            times, ranges = decoded[(key, path)]
            start, end = record[f"videos/{key}/from_timestamp"], record[f"videos/{key}/to_timestamp"]
            half = 0.5 / meta.fps
            inside = (times >= start - half) & (times < end - half)
            n = int(inside.sum())
            counts[key].append(n)
            if n != expected_lengths[ep]:
                errors.append(f"episode {ep} {key}: {n} video frames, source {expected_lengths[ep]}")
            elif ranges[inside, 1].max() - ranges[inside, 0].min() <= 1:
                errors.append(f"episode {ep} {key}: constant stream (value {ranges[inside, 1].max()})")
    return {"ok": not errors, "episodes": int(meta.total_episodes), "errors": errors}
