"""Sharded conversion on datatrove's local executor: frames/s with 1 and 2 tasks (2 cameras, 128²) on the
same 10 Lift demos, and what the single finish step (merge with `aggregate_datasets`, γ calibration and
annotation, verification) costs on top of the shards.

Run: .venv/bin/python benchmarks/bench_convert_sharded.py   -> benchmarks/results/convert_sharded.json
(collects 10 scripted Lift demos first if `benchmarks/.cache/lift10.hdf5` is missing; ~8 minutes in all)
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bench_convert import CACHE, ensure_demos

DEMOS = CACHE / "lift10.hdf5"
OUT = Path(__file__).parent / "results" / "convert_sharded.json"
EPISODES = 10

# One conversion in a fresh process; the finish step is timed by wrapping Converter.finish.
CHILD = """
import json, resource, sys, time
from pathlib import Path
import lerobot_index
from lerobot_index.converters import convert as module
src, root, tasks = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
finish, timed = module.Converter.finish, {}
def timed_finish(self, *args, **kwargs):
    start = time.perf_counter()
    try:
        return finish(self, *args, **kwargs)
    finally:
        timed["finish_seconds"] = time.perf_counter() - start
module.Converter.finish = timed_finish
start = time.perf_counter()
result = module.convert([src], module.ConvertOptions(repo_id="bench/lift", root=root, tasks=tasks,
                        workers=tasks, aperture="signed", image_size=128, progress=False))
seconds = time.perf_counter() - start
print(json.dumps({"frames": result.frames, "episodes": result.episodes, "exit": result.exit_code,
                  "seconds": seconds, **timed,
                  "rss_self_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "rss_children_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))
"""


def run(tasks: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(DEMOS), f"{tmp}/ds", str(tasks)],
            capture_output=True,
            text=True,
            check=True,
        )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["shards_seconds"] = result["seconds"] - result["finish_seconds"]
    result["frames_per_s"] = result["frames"] / result["seconds"]
    result["finish_share"] = result["finish_seconds"] / result["seconds"]
    return result


def main() -> None:
    ensure_demos(DEMOS, EPISODES)
    one, two = run(1), run(2)
    results = {
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "input": f"{EPISODES} scripted Lift / FDH-6 demos, 30 Hz, 2 cameras rendered at 128², AV1 videos",
        "local_1_task": one,
        "local_2_tasks": two,
        "speedup_2_tasks": one["seconds"] / two["seconds"],
        "note": "seconds over the whole command (planning, shards, finish); finish = merge "
        "(aggregate_datasets) + γ calibration and annotation + verification, run once after all shards",
    }
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
