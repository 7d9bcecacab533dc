"""The diffusion hand decoder's two parameterisations: ε-prediction and clean-chunk ("sample") prediction."""

import pytest
import torch

from lerobot_index.features import HAND_DIMS
from lerobot_index.policy.hand_decoder import DecoderCondition, DiffusionHandDecoder
from tests.policy.factories import small_config

GLOBAL_DIM, LOCAL_DIM = 16, 7


def _decoder(prediction_type: str, **overrides) -> DiffusionHandDecoder:
    torch.manual_seed(0)
    config = small_config(stage="2", decoder_prediction_type=prediction_type, **overrides)
    return DiffusionHandDecoder(config, GLOBAL_DIM, LOCAL_DIM)


def _condition(batch_size: int, horizon: int) -> DecoderCondition:
    g = torch.Generator().manual_seed(1)
    global_cond = torch.randn(batch_size, GLOBAL_DIM, generator=g)
    return DecoderCondition(global_cond, torch.randn(batch_size, horizon, LOCAL_DIM, generator=g))


@pytest.mark.parametrize(("prediction_type", "zero_loss"), [("sample", True), ("epsilon", False)])
def test_loss_target_is_the_clean_chunk_only_for_sample_prediction(prediction_type, zero_loss):
    decoder = _decoder(prediction_type)
    horizon = decoder.config.horizon
    target = torch.rand(3, horizon, HAND_DIMS) * 2 - 1
    decoder._predict = lambda x, timestep, cond: target  # an oracle that knows the clean chunk
    loss, _ = decoder.loss(target, _condition(3, horizon), None)
    assert (loss.item() == 0.0) == zero_loss


@pytest.mark.parametrize("scheduler", ["DDIM", "DDPM"])
def test_sample_prediction_sampler_lands_on_the_predicted_clean_chunk(scheduler):
    decoder = _decoder("sample", noise_scheduler=scheduler, num_inference_steps=10)
    horizon = decoder.config.horizon
    clean = torch.linspace(-0.9, 0.9, horizon * HAND_DIMS).view(1, horizon, HAND_DIMS).repeat(2, 1, 1)
    decoder._predict = lambda x, timestep, cond: clean
    torch.manual_seed(0)
    out = decoder.sample(_condition(2, horizon))
    assert torch.allclose(out, clean, atol=1e-4)
