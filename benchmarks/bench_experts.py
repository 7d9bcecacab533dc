"""Scripted expert success rates over 50 seeds and demonstrations per minute with 1 and 2 workers.

Run: .venv/bin/python benchmarks/bench_experts.py   -> benchmarks/results/experts.json
"""

from __future__ import annotations

import json
import platform
import tempfile
import time
from pathlib import Path

from lerobot_index.experts.collect import collect
from lerobot_index.experts.episodes import make_expert_env, run_expert_episode

SEEDS = 50
OUT = Path(__file__).parent / "results" / "experts.json"
CASES = [("Lift", "fdh6"), ("Lift", "inspire"), ("Stack", "fdh6")]


def success_over_seeds(task: str, hand: str) -> dict:
    env = make_expert_env(task, hand)
    start = time.perf_counter()
    outcomes = [run_expert_episode(env, seed) for seed in range(SEEDS)]
    seconds = time.perf_counter() - start
    env.close()
    ok = [e.seed for e in outcomes if e.success]
    return {
        "successes": len(ok),
        "seeds": SEEDS,
        "success_rate": round(len(ok) / SEEDS, 3),
        "failed_seeds": [e.seed for e in outcomes if not e.success],
        "mean_length_steps": round(sum(len(e) for e in outcomes) / SEEDS, 1),
        "demos_per_minute_1_worker": round(60 * len(ok) / seconds, 1),
    }


def demos_per_minute(task: str, hand: str, workers: int, demos: int = 10) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        collect(task, hand, demos, Path(tmp) / "demo.hdf5", workers=workers, progress=False)
        return round(60 * demos / (time.perf_counter() - start), 1)


def main() -> None:
    results = {"machine": platform.processor() or platform.machine(), "control_freq": 30, "cases": {}}
    for task, hand in CASES:
        results["cases"][f"{task}/{hand}"] = success_over_seeds(task, hand)
        print(task, hand, results["cases"][f"{task}/{hand}"], flush=True)
    results["collect_lift_fdh6_30_demos_per_minute"] = {
        w: demos_per_minute("Lift", "fdh6", w, 30) for w in (1, 2)
    }
    print(results["collect_lift_fdh6_30_demos_per_minute"])
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":  # spawn workers re-import this file
    main()
