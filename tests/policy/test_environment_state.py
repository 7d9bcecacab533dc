"""`observation.environment_state` (the objects' poses) as a context token of the `tiny` backbone."""

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import OBS_ENV_STATE

from tests.policy.factories import small_config, training_batch

ENV_DIM = 13  # Lift's object-state on the GR-1


def _policy(seed=0, **overrides):
    from lerobot_index.modeling_index import IndexPolicy

    config = small_config(**overrides)
    config.input_features[OBS_ENV_STATE] = PolicyFeature(FeatureType.ENV, (ENV_DIM,))
    torch.manual_seed(seed)
    return IndexPolicy(config)


def _batch(batch_size=2, seed=0):
    batch = training_batch(batch_size, seed=seed)
    batch[OBS_ENV_STATE] = torch.randn(batch_size, ENV_DIM, generator=torch.Generator().manual_seed(seed))
    return batch


def _context(policy, batch):
    with torch.no_grad():
        return policy.model.backbone.encode(batch).z


def test_the_context_follows_the_environment_state_when_the_dataset_has_it():
    policy = _policy()
    batch = _batch()
    moved = {**batch, OBS_ENV_STATE: batch[OBS_ENV_STATE] + 1.0}
    assert (_context(policy, batch) - _context(policy, moved)).abs().max() > 1e-3


def test_with_use_environment_state_false_the_context_ignores_it():
    policy = _policy(use_environment_state=False)
    batch = _batch()
    moved = {**batch, OBS_ENV_STATE: batch[OBS_ENV_STATE] + 1.0}
    assert torch.equal(_context(policy, batch), _context(policy, moved))


def _fit(policy, batch, steps=150):
    optimizer = torch.optim.Adam(policy.parameters(), lr=3e-3)
    for _ in range(steps):
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        torch.manual_seed(0)
        return float(policy.forward(batch)[0])


def test_stage1_fits_eef_chunks_that_only_the_environment_state_explains():
    # Every sample shows the same images, state and history; only the object pose and the chunk differ,
    # as with two cubes placed apart and seen from the same start pose.
    batch = _batch(batch_size=8)
    for key in ("observation.images.global", "observation.images.wrist", "observation.state"):
        batch[key] = batch[key][:1].expand_as(batch[key]).clone()
    batch["observation.hand_history"] = batch["observation.hand_history"][:1].expand(8, -1).clone()
    direction = torch.tanh(batch[OBS_ENV_STATE][:, :3])  # where the cube is -> where the hand goes
    batch["action"][..., :3] = direction[:, None, :].expand(-1, 8, -1)
    with_state = _fit(_policy(seed=1), batch)
    without = _fit(_policy(seed=1, use_environment_state=False), batch)
    assert with_state < 0.3 * without, (with_state, without)
