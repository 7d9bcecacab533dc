"""The total loss falls when overfitting a handful of episodes (real dataset, real preprocessor)."""

import pytest
import torch
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_pre_post_processors
from lerobot.utils.feature_utils import dataset_to_policy_features

from lerobot_index.modeling_index import IndexPolicy
from tests.policy.factories import SMALL

STEPS = 200  # ε-prediction falls slowest: ~1.0 -> ~0.7 in 200 steps at this size


def _batches(dataset, config, n_batches=2, batch_size=8):
    features = dataset_to_policy_features(dataset.meta.features)
    config.input_features = {k: f for k, f in features.items() if not k.startswith("action")}
    config.output_features = {"action": features["action"]}
    chunked = LeRobotDataset(
        dataset.repo_id,
        root=dataset.root,
        delta_timestamps=resolve_delta_timestamps(config, dataset.meta),
        video_backend="pyav",
    )
    pre, _ = make_pre_post_processors(config, dataset_stats=dataset.meta.stats, dataset_meta=dataset.meta)
    loader = torch.utils.data.DataLoader(
        chunked, batch_size=batch_size, shuffle=True, generator=torch.Generator().manual_seed(0)
    )
    batches = []
    for batch, _ in zip(loader, range(n_batches), strict=False):
        batches.append(pre(batch))
    return batches


def _overfit(dataset, **overrides):
    from lerobot_index.configuration_index import IndexConfig

    torch.manual_seed(0)
    config = IndexConfig(device="cpu", push_to_hub=False, **{**SMALL, **overrides})
    batches = _batches(dataset, config)
    policy = IndexPolicy(config)
    optimizer = torch.optim.AdamW([{**g, "lr": 3e-3} for g in policy.get_optim_params()])
    losses = []
    for step in range(STEPS):
        loss, _ = policy.forward(batches[step % len(batches)])
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)
        optimizer.step()
        policy.update()
        losses.append(loss.item())
    return losses


@pytest.mark.parametrize(
    "overrides",
    [
        {"stage": "1"},
        {"stage": "2"},
        {"stage": "2", "decoder_prediction_type": "sample"},
        {"stage": "2", "hand_decoder": "mlp"},
    ],
    ids=["stage1", "stage2_diffusion", "stage2_diffusion_sample", "stage2_mlp"],
)
def test_total_loss_falls_when_overfitting_a_few_episodes(policy_dataset, overrides):
    losses = _overfit(policy_dataset, **overrides)
    first, last = sum(losses[:20]) / 20, sum(losses[-20:]) / 20
    assert last < 0.8 * first, f"mean loss of the first 20 steps {first:.3f}, of the last 20 {last:.3f}"
