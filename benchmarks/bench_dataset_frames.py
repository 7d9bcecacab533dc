"""Camera frames as AV1 videos (LeRobot's default) vs PNG frames (`convert --no-videos`): conversion time,
size on disk, and the time to load one training sample, the cost a CPU training's data loader pays per
sample (the demo's 64² cameras, 10 scripted Lift demos).

Run: .venv/bin/python benchmarks/bench_dataset_frames.py   -> benchmarks/results/dataset_frames.json
"""

from __future__ import annotations

import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

OUT = Path(__file__).parent / "results" / "dataset_frames.json"
EPISODES = 10
SIZE = 64
SAMPLES = 256


def disk_mb(root: Path) -> float:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 2**20


def sample_ms(root: Path) -> dict:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("bench/frames", root=root, video_backend="pyav")
    order = np.random.default_rng(0).integers(0, len(ds), SAMPLES)
    ds[int(order[0])]  # opens the files once, as a data loader worker does
    start = time.perf_counter()
    for i in order:
        ds[int(i)]
    per_sample = 1000 * (time.perf_counter() - start) / SAMPLES
    return {"ms_per_sample": round(per_sample, 2), "ms_per_batch_32": round(32 * per_sample, 1)}


def main() -> None:
    from lerobot_index.converters.convert import ConvertOptions, convert

    from lerobot_index.experts.collect import collect

    results: dict = {
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "episodes": EPISODES,
        "image_size": SIZE,
        "cameras": 2,
        "load_average_before": round(os.getloadavg()[0], 2),
    }
    with tempfile.TemporaryDirectory() as tmp:
        demos = Path(tmp) / "lift.hdf5"
        collect("Lift", "fdh6", episodes=EPISODES, out=demos, seed=0, workers=2, progress=False)
        for name, use_videos in (("videos", True), ("png", False)):
            root = Path(tmp) / name
            start = time.perf_counter()
            result = convert(
                [demos],
                ConvertOptions(
                    repo_id="bench/frames",
                    root=root,
                    image_size=SIZE,
                    aperture="signed",
                    use_videos=use_videos,
                    workers=2,
                    progress=False,
                ),
            )
            entry = {
                "frames": result.frames,
                "convert_seconds": round(time.perf_counter() - start, 1),
                "disk_mb": round(disk_mb(root), 1),
                **sample_ms(root),
            }
            results[name] = entry
            print(name, entry, flush=True)
    videos, png = results["videos"], results["png"]
    results["png_vs_videos"] = {
        "sample_load_speedup": round(videos["ms_per_sample"] / png["ms_per_sample"], 1),
        "disk_ratio": round(png["disk_mb"] / videos["disk_mb"], 1),
        "convert_time_ratio": round(png["convert_seconds"] / videos["convert_seconds"], 2),
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results["png_vs_videos"]))


if __name__ == "__main__":
    main()
