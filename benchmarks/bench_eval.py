"""`lerobot-index eval` wall time per control step, rendering every frame vs only the frames the policy reads.

Untrained policies (the weights do not change the cost of a step, only how long episodes last, so every
episode runs its fixed length): tiny InDex (Stage 1 + DDPM-100 hand decoder), LeRobot's ACT and Diffusion
Policy from the `policies_configs/` presets, two 64² cameras, Lift with the FDH-6, one worker process, one
torch thread; the env build (~5 s) is inside both timings. Both settings give identical episode records
(tests/analysis/test_eval_render_skipping.py).

Run: .venv/bin/python benchmarks/bench_eval.py [--episodes 3] [--length 150]  -> benchmarks/results/eval.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import bench_policy  # its `build` makes the same preset policies

OUT = Path(__file__).parent / "results" / "eval.json"
IMAGE = 64
bench_policy.IMAGE = IMAGE  # its feature builder reads the camera size from there
POLICIES = {"index": "index_ddpm100", "act": "act", "diffusion": "diffusion"}


def save_checkpoint(name: str, directory: Path) -> Path:
    from lerobot.policies.factory import make_pre_post_processors

    policy, _ = bench_policy.build(name)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=None)
    for part in (policy, pre, post):
        part.save_pretrained(directory)
    return directory


def seconds_per_step(checkpoint: Path, out: Path, skip: bool, episodes: int, length: int) -> float:
    from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy

    settings = EvalSettings(
        checkpoint,
        out,
        ["Lift"],
        n_episodes=episodes,
        episode_length=length,
        max_videos=0,
        skip_unread_renders=skip,
    )
    start = time.perf_counter()
    evaluate_policy(settings)
    return (time.perf_counter() - start) / (episodes * length)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--length", type=int, default=150, help="control steps per episode")
    args = parser.parse_args()
    results = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count()}
    results.update(episodes=args.episodes, length=args.length, image_size=IMAGE, policies={})
    with tempfile.TemporaryDirectory() as tmp:
        for kind, name in POLICIES.items():
            checkpoint = save_checkpoint(name, Path(tmp) / kind)
            load = os.getloadavg()[0]
            every, skipping = (
                seconds_per_step(checkpoint, Path(tmp) / f"{kind}_{skip}", skip, args.episodes, args.length)
                for skip in (False, True)
            )
            results["policies"][kind] = {
                "every_frame_s_per_step": round(every, 4),
                "read_frames_only_s_per_step": round(skipping, 4),
                "speedup": round(every / skipping, 2),
                "load_average_before": round(load, 2),
            }
            print(kind, results["policies"][kind], flush=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
