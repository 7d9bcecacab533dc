"""Converter speed and memory: frames/s with 1 and 2 workers (2 cameras, 128²) against a bare render+encode
loop over the same episodes, and peak RSS converting 10 vs 50 episodes.

Run: .venv/bin/python benchmarks/bench_convert.py   -> benchmarks/results/convert.json
(collects 50 scripted Lift demos first if `benchmarks/.cache/lift50.hdf5` is missing; ~20 minutes in all)
"""

from __future__ import annotations

import json
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

CACHE = Path(__file__).parent / ".cache"
DEMOS = CACHE / "lift50.hdf5"
OUT = Path(__file__).parent / "results" / "convert.json"
CAMERAS = {"global": "agentview", "wrist": "robot0_eye_in_right_hand"}
SIZE = 128
SPEED_EPISODES = 10

CONVERT_CHILD = """
import sys, time, json, resource
from pathlib import Path
import lerobot_index
from lerobot_index.converters.convert import ConvertOptions, convert
src, root, workers, n = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
start = time.perf_counter()
result = convert([src], ConvertOptions(repo_id="bench/lift", root=root, workers=workers,
                 episodes=list(range(n)), aperture="signed", progress=False))
seconds = time.perf_counter() - start
print(json.dumps({"frames": result.frames, "seconds": seconds, "exit": result.exit_code,
                  "rss_self_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "rss_children_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))
"""


def ensure_demos(path: Path = DEMOS, episodes: int = 50) -> None:
    """Scripted Lift demos at `path` (collected once, then reused)."""
    if path.exists():
        return
    from lerobot_index.experts.collect import collect

    path.parent.mkdir(exist_ok=True)
    collect("Lift", "fdh6", episodes=episodes, out=path, seed=0, workers=2)


def run_convert(workers: int, episodes: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [sys.executable, "-c", CONVERT_CHILD, str(DEMOS), f"{tmp}/ds", str(workers), str(episodes)],
            capture_output=True,
            text=True,
            check=True,
        )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["frames_per_s"] = result["frames"] / result["seconds"]
    result["peak_rss_mb"] = max(result["rss_self_mb"], result["rss_children_mb"])
    return result


def bare_render_encode(episodes: int) -> dict:
    """The physical floor: set each state, render both cameras, encode with PyAV (LeRobot's codec settings),
    nothing else (no checks, no dataset, no γ)."""
    import av
    from lerobot_index.converters.robosuite_replay import RobosuiteReplayer
    from lerobot_index.converters.sources import open_source

    import lerobot_index  # noqa: F401

    source, _ = open_source(DEMOS)
    replayer = RobosuiteReplayer(source, "fdh6", CAMERAS, SIZE)
    frames = 0
    start = time.perf_counter()
    with h5py.File(DEMOS) as f, tempfile.TemporaryDirectory() as tmp:
        for name in source.demos[:episodes]:
            demo = f["data"][name]
            states = demo["states"][()]
            replayer.load(demo, states)
            containers, streams = {}, {}
            for role in CAMERAS:
                containers[role] = av.open(f"{tmp}/{name}_{role}.mp4", "w")
                stream = containers[role].add_stream("libsvtav1", rate=30)
                stream.width = stream.height = SIZE
                stream.pix_fmt = "yuv420p"
                stream.options = {"crf": "30", "g": "2", "preset": "12"}
                streams[role] = stream
            for images in replayer.frames(states):
                for role, image in images.items():
                    for packet in streams[role].encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                        containers[role].mux(packet)
                frames += 1
            for role, container in containers.items():
                for packet in streams[role].encode():
                    container.mux(packet)
                container.close()
    seconds = time.perf_counter() - start
    replayer.close()
    return {"frames": frames, "seconds": seconds, "frames_per_s": frames / seconds}


def main() -> None:
    ensure_demos()
    bare = bare_render_encode(SPEED_EPISODES)
    one = run_convert(1, SPEED_EPISODES)
    two = run_convert(2, SPEED_EPISODES)
    fifty = run_convert(1, 50)
    with h5py.File(DEMOS) as f:
        lengths = [len(f["data"][d]["actions"]) for d in f["data"]]
    results = {
        "machine": platform.processor() or platform.machine(),
        "cpus": __import__("os").cpu_count(),
        "input": "scripted Lift / FDH-6 demos, 30 Hz",
        "cameras": CAMERAS,
        "image_size": SIZE,
        "episodes_speed": SPEED_EPISODES,
        "mean_episode_frames": float(np.mean(lengths)),
        "bare_render_encode": bare,
        "convert_1_worker": one,
        "convert_2_workers": two,
        "convert_1_worker_50_episodes": fifty,
        "ratio_1_worker_to_bare": one["frames_per_s"] / bare["frames_per_s"],
        "ratio_2_workers_to_bare": two["frames_per_s"] / bare["frames_per_s"],
        "peak_rss_mb_10_vs_50": [one["peak_rss_mb"], fifty["peak_rss_mb"]],
        "note": "frames/s over the whole command (env build, checks, γ calibration, merge, verification "
        "included); the bare loop excludes all of that",
        "self_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
