"""Scripted expert success rates over 50 seeds and demonstrations per minute with 1 and 2 workers.

Run: .venv/bin/python benchmarks/bench_experts.py [--cases Lift/fdh6,Stack/fdh6] [--skip-workers]
     [--ready-hand]
     -> benchmarks/results/experts.json (cases measured in this run replace their old entries; with
     --ready-hand, under `cases_ready_hand`)

Success is robosuite's `_check_success` at the end of each episode, over seeds 0-49. Collection rates are
wall-clock rates of `collect` (env build included) over 10 seeds with 1 and 2 worker processes: attempts
per minute, and demos per minute = attempts per minute x success rate; the load average before each
measurement is stored beside it (the machine has 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from lerobot_index.experts.collect import collect
from lerobot_index.experts.episodes import EXPERTS, make_expert_env, run_expert_episode

SEEDS = 50
WORKER_ATTEMPTS = 10
OUT = Path(__file__).parent / "results" / "experts.json"
CASES = [f"{task}/fdh6" for task in EXPERTS] + ["Lift/inspire"]


def success_over_seeds(task: str, hand: str, ready_hand: bool) -> dict:
    env = make_expert_env(task, hand, ready_hand=ready_hand)
    load = os.getloadavg()[0]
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
        "seconds_per_episode": round(seconds / SEEDS, 2),
        "load_average_before": round(load, 2),
    }


def demos_per_minute(task: str, hand: str, workers: int, success_rate: float, ready_hand: bool) -> dict:
    """`collect` over a fixed number of seeds (WORKER_ATTEMPTS): attempts per minute is what the workers
    change; demos per minute = attempts per minute x the 50-seed success rate (a 6 % task would need ~170
    attempts for 10 demos). The demos this collect kept are stored too."""
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        summary = collect(
            task,
            hand,
            WORKER_ATTEMPTS,
            Path(tmp) / "demo.hdf5",
            workers=workers,
            max_attempts=WORKER_ATTEMPTS,
            progress=False,
            ready_hand=ready_hand,
        )
        minutes = (time.perf_counter() - start) / 60
    attempts_per_minute = summary["attempted"] / minutes
    return {
        "attempts": summary["attempted"],
        "demos_kept": summary["demos"],
        "attempts_per_minute": round(attempts_per_minute, 2),
        "demos_per_minute": round(attempts_per_minute * success_rate, 2),
        "load_average_before": round(load, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated TASK/HAND")
    parser.add_argument("--skip-workers", action="store_true", help="success rates only")
    parser.add_argument(
        "--ready-hand", action="store_true", help="episodes start with the hand pre-shaped (cases_ready_hand)"
    )
    parser.add_argument(
        "--rates-only", action="store_true", help="collection rates only, with the stored success rates"
    )
    args = parser.parse_args()
    section = "cases_ready_hand" if args.ready_hand else "cases"
    for case in args.cases.split(","):
        task, hand = case.split("/")
        stored = _load().get(section, {})
        entry = stored[case] if args.rates_only else success_over_seeds(task, hand, args.ready_hand)
        if not args.skip_workers:
            rate = entry["success_rate"]
            entry["collect"] = {
                str(w): demos_per_minute(task, hand, w, rate, args.ready_hand) for w in (1, 2)
            }
        print(case, entry, flush=True)
        _store(section, case, entry)


def _load() -> dict:
    return json.loads(OUT.read_text()) if OUT.exists() else {}


def _store(section: str, case: str, entry: dict) -> None:
    """Read, update, write at once: two runs side by side (one per hand start) keep each other's cases."""
    results = _load()
    results.update(machine=platform.processor() or platform.machine(), cpus=os.cpu_count(), control_freq=30)
    results.pop("collect_lift_fdh6_30_demos_per_minute", None)  # superseded by the per-case rates
    results.setdefault(section, {})[case] = entry
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":  # spawn workers re-import this file
    main()
