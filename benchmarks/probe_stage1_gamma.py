"""Stage 1's γ̂ on demonstration frames against the dataset's γ: does a trained InDex fit the intent?

Usage: .venv/bin/python benchmarks/probe_stage1_gamma.py CHECKPOINT/pretrained_model [DATASET_ROOT]
(a two-stage InDex checkpoint of lerobot-train; its `pretrained_model_ema` sibling is what is probed). Every
40th episode, every 3rd frame: the mean over the chunk of the target γ and of one γ̂ sampled as at deployment.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.train import TrainPipelineConfig
from lerobot.datasets.factory import make_dataset
from lerobot.policies.factory import make_policy, make_pre_post_processors

import lerobot_index  # noqa: F401  (registers the policy)
from lerobot_index.intent.processor import INDEX_GAMMA_TARGET

RISING = (0.2, 0.9)
"""Target γ between these: the closure under way."""


def probe(checkpoint: Path, dataset_root: str | None) -> None:
    ema = checkpoint.parent / "pretrained_model_ema"
    cfg = TrainPipelineConfig.from_pretrained(checkpoint)
    if dataset_root:
        cfg.dataset.root = dataset_root
    dataset = make_dataset(cfg)
    policy_cfg = PreTrainedConfig.from_pretrained(ema)
    policy_cfg.pretrained_path, policy_cfg.device = ema, "cpu"
    policy = make_policy(policy_cfg, ds_meta=dataset.meta).eval()
    preprocessor, _ = make_pre_post_processors(policy_cfg, pretrained_path=str(ema))
    torch.manual_seed(0)
    episodes = dataset.meta.episodes
    for ep in range(0, dataset.meta.total_episodes, 40):
        lo, hi = int(episodes["dataset_from_index"][ep]), int(episodes["dataset_to_index"][ep])
        rows = []
        for i in range(lo, hi, 3):
            item = dataset[i]
            frame = {k: v[None] if isinstance(v, torch.Tensor) else [v] for k, v in item.items()}
            batch = preprocessor(frame)
            with torch.no_grad():
                _, _, gamma_hat = policy.model.predict_chunk(batch)
            rows.append((float(batch[INDEX_GAMMA_TARGET][0].mean()), float(gamma_hat[0].mean())))
        target, predicted = np.array(rows).T
        rising, closed = (target > RISING[0]) & (target < RISING[1]), target >= RISING[1]
        print(
            f"episode {ep} ({item['task']}): mean |γ̂ - γ| {np.abs(predicted - target).mean():.3f}; "
            f"closing ({rising.sum()} frames): γ {target[rising].mean():.2f}, "
            f"γ̂ {predicted[rising].mean():.2f}; closed ({closed.sum()}): γ̂ {predicted[closed].mean():.2f}"
        )


if __name__ == "__main__":
    torch.set_num_threads(1)
    probe(Path(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else None)
