"""InDex (tiny) against LeRobot's Diffusion Policy and ACT on the same features: per-query latency at
batch 1, training step time and peak memory at one batch size, parameter counts.

Features: the robosuite_dex env's (two 128² cameras, 12-D state, 18-D hand history, 12-D action); the
baselines are the `policies_configs/` presets (ImageNet weights off, horizon 8, 6 actions per query).
Latency = `reset(); select_action(obs)` (one full chunk prediction), median and p10-p90 over REPEATS
after WARMUP queries, all models in the same process, one torch thread (the 2-core machine is shared).
Training = forward + backward + AdamW step on a synthetic normalised batch; each model trains in its own
subprocess, where a sampler thread records the peak resident memory above the process's RSS after imports
(model, optimizer state, activations).

Run: .venv/bin/python benchmarks/bench_policy.py   -> benchmarks/results/policy.json
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import statistics
import threading
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).parent / "results" / "policy.json"
IMAGE = 128
WARMUP = 3


def _features():
    from lerobot.envs.utils import env_to_policy_features

    import lerobot_index  # noqa: F401
    from lerobot_index.envs.configs import RobosuiteDexEnvConfig

    return env_to_policy_features(RobosuiteDexEnvConfig(image_size=IMAGE))


def build(name: str):
    """(policy, kind) for a benchmark entry: index_ddpm100 / index_ddim10 / diffusion / act."""
    import lerobot.policies  # noqa: F401
    from lerobot.configs.train import TrainPipelineConfig
    from lerobot.configs.types import FeatureType
    from lerobot.policies.factory import get_policy_class

    import lerobot_index  # noqa: F401  registers `index` (plain Python does no plugin discovery)

    preset = {"index": "index_full_stage2", "diffusion": "diffusion_baseline", "act": "act_baseline"}
    kind = name.split("_")[0]
    cfg = TrainPipelineConfig.from_pretrained(
        ROOT / "policies_configs" / f"{preset[kind]}.json", cli_args=["--dataset.root=/nowhere"]
    ).policy
    if name == "index_ddim10":
        cfg.noise_scheduler, cfg.num_inference_steps = "DDIM", 10
    if name.startswith("index_stage"):
        cfg.stage = name.removeprefix("index_stage")
    features = _features()
    cfg.input_features = {k: f for k, f in features.items() if f.type is not FeatureType.ACTION}
    cfg.output_features = {k: f for k, f in features.items() if f.type is FeatureType.ACTION}
    torch.manual_seed(0)
    return get_policy_class(cfg.type)(cfg), kind


def observation(batch_size: int = 1, steps: int | None = None) -> dict:
    shape = (batch_size,) if steps is None else (batch_size, steps)
    obs = {
        "observation.images.global": torch.rand(*shape, 3, IMAGE, IMAGE),
        "observation.images.wrist": torch.rand(*shape, 3, IMAGE, IMAGE),
        "observation.state": torch.randn(*shape, 12),
        "observation.hand_history": torch.randn(*shape, 18),
    }
    obs["task"] = ["lift the red cube"] * batch_size
    return obs


def training_batch(policy, kind: str, batch_size: int) -> dict:
    horizon = policy.config.horizon if kind != "act" else policy.config.chunk_size
    steps = policy.config.n_obs_steps if kind == "diffusion" else None
    batch = observation(batch_size, steps)
    batch["action"] = torch.rand(batch_size, horizon, 12) * 2 - 1
    batch["action_is_pad"] = torch.zeros(batch_size, horizon, dtype=torch.bool)
    batch["index.gamma_target"] = torch.rand(batch_size, horizon)
    return batch


def quantiles(values: list[float]) -> dict:
    q = statistics.quantiles(values, n=10)
    return {"median_s": statistics.median(values), "p10_s": q[0], "p90_s": q[-1], "n": len(values)}


def latency(name: str, repeats: int) -> dict:
    policy, _ = build(name)
    policy.eval()
    obs = observation()
    times = []
    with torch.inference_mode():
        for i in range(WARMUP + repeats):
            policy.reset()
            start = time.perf_counter()
            policy.select_action(obs)
            if i >= WARMUP:
                times.append(time.perf_counter() - start)
    return {**quantiles(times), "params": sum(p.numel() for p in policy.parameters())}


def _rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


class PeakRss(threading.Thread):
    """Samples this process's RSS every 2 ms until stopped; `peak` is the largest value seen (MiB)."""

    def __init__(self):
        super().__init__(daemon=True)
        self.peak = _rss_mib()
        self.running = True

    def run(self) -> None:
        while self.running:
            self.peak = max(self.peak, _rss_mib())
            time.sleep(0.002)


def _train_worker(name: str, batch_size: int, steps: int, queue) -> None:
    torch.set_num_threads(1)
    import lerobot.policies  # noqa: F401  imports first: the baseline RSS includes them

    import lerobot_index  # noqa: F401

    before = _rss_mib()
    sampler = PeakRss()
    sampler.start()
    policy, kind = build(name)
    policy.train()
    optimizer = torch.optim.AdamW(
        policy.get_optim_params() if kind == "index" else policy.parameters(), lr=1e-4
    )
    batch = training_batch(policy, kind, batch_size)
    times = []
    for i in range(WARMUP + steps):
        start = time.perf_counter()
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if i >= WARMUP:
            times.append(time.perf_counter() - start)
    sampler.running = False
    sampler.join()
    queue.put({**quantiles(times), "peak_rss_growth_mib": sampler.peak - before, "batch_size": batch_size})


def train_step(name: str, batch_size: int, steps: int) -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_train_worker, args=(name, batch_size, steps, queue))
    proc.start()
    proc.join()
    if proc.exitcode != 0:
        raise RuntimeError(f"training benchmark of {name} failed (exit code {proc.exitcode})")
    return queue.get(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="timed queries per model")
    parser.add_argument("--batch-size", type=int, default=32, help="training batch size")
    parser.add_argument("--train-steps", type=int, default=5, help="timed training steps per model")
    args = parser.parse_args()
    torch.set_num_threads(1)

    lat = {
        name: latency(name, args.repeats) for name in ("index_ddpm100", "index_ddim10", "diffusion", "act")
    }
    train = {
        name: train_step(name, args.batch_size, args.train_steps)
        for name in ("index_stage1", "index_stage2", "diffusion", "act")
    }
    base = lat["index_ddpm100"]["median_s"]
    results = {
        "machine": platform.processor() or platform.machine(),
        "torch_threads": 1,
        "image_size": IMAGE,
        "cameras": 2,
        "warmup": WARMUP,
        "budget_s": 0.2,
        "latency_batch1": lat,
        "latency_ratio_vs_index_ddpm100": {k: v["median_s"] / base for k, v in lat.items()},
        "train_step": train,
        "train_step_ratio_diffusion_over_index_stage2": train["diffusion"]["median_s"]
        / train["index_stage2"]["median_s"],
        "peak_memory_ratio_diffusion_over_index_stage2": train["diffusion"]["peak_rss_growth_mib"]
        / max(train["index_stage2"]["peak_rss_growth_mib"], 1e-9),
        "notes": "latency: reset()+select_action at batch 1, one thread; train: forward+backward+AdamW, "
        "own subprocess each, peak RSS above the post-import RSS (sampled every 2 ms)",
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
