"""robosuite_dex env steps per second with 0, 1 and 2 cameras at 128x128 (Lift, FDH-6, 30 Hz).

Run: .venv/bin/python benchmarks/bench_env_steps.py   -> benchmarks/results/env_steps.json
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np

from lerobot_index.envs.gym_env import DEFAULT_CAMERAS, RobosuiteDexEnv

STEPS = 60
OUT = Path(__file__).parent / "results" / "env_steps.json"


def steps_per_second(env: RobosuiteDexEnv) -> float:
    env.reset(seed=0)
    action = np.zeros(12, dtype=np.float32)
    action[6:] = env.sim.hand.joint_limits[:, 0]
    env.step(action)  # first step builds the renderer
    start = time.perf_counter()
    for _ in range(STEPS):
        env.step(action)
    return STEPS / (time.perf_counter() - start)


def make(cameras: int, fast_render: bool = True) -> RobosuiteDexEnv:
    return RobosuiteDexEnv(
        task="Lift",
        image_size=128,
        use_cameras=cameras > 0,
        wrist_camera=DEFAULT_CAMERAS["wrist"] if cameras == 2 else None,
        fast_render=fast_render,
    )


def main() -> None:
    results = {
        "machine": platform.processor() or platform.machine(),
        "task": "Lift",
        "hand": "fdh6",
        "control_freq": 30,
        "image_size": 128,
        "steps": STEPS,
        "steps_per_second": {},
    }
    for label, cameras, fast in [
        ("0 cameras", 0, True),
        ("1 camera", 1, True),
        ("2 cameras", 2, True),
        ("2 cameras, default render flags", 2, False),
    ]:
        env = make(cameras, fast)
        rate = steps_per_second(env)
        env.close()
        results["steps_per_second"][label] = round(rate, 1)
        print(f"{label:34s} {rate:6.1f} steps/s")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
