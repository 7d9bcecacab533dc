"""LeRobot's policy API on InDex: queues, batch hygiene, padding, the γ timing intervention."""

import pytest
import torch

from lerobot_index.features import EEF_DIMS
from lerobot_index.policy.flow_head import shift_gamma
from tests.policy.factories import assert_same, clone, observation, small_policy, training_batch

VARIANTS = {
    "stage1": {"stage": "1"},
    "stage2": {"stage": "2"},
    "joint_mlp": {"stage": "joint", "hand_decoder": "mlp"},
    "native": {"head": "native"},
    "direct_projection": {"head": "direct_projection"},
}


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("method", ["forward", "select_action"])
def test_forward_and_select_action_do_not_mutate_the_batch(variant, method):
    policy = small_policy(**VARIANTS[variant])
    batch = training_batch() if method == "forward" else observation()
    before = clone(batch)
    getattr(policy.train(method == "forward"), method)(batch)
    assert_same(batch, before)


@pytest.mark.parametrize("variant", VARIANTS)
def test_padded_steps_are_excluded_from_the_loss(variant):
    policy = small_policy(**VARIANTS[variant])
    batch = training_batch()
    batch["action_is_pad"][:, 5:] = True
    torch.manual_seed(0)
    loss, _ = policy.forward(batch)
    garbage = clone(batch)
    garbage["action"][:, 5:] = 50.0
    garbage["index.gamma_target"][:, 5:] = 1.0 - garbage["index.gamma_target"][:, 5:]
    torch.manual_seed(0)
    loss_garbage, _ = policy.forward(garbage)
    torch.testing.assert_close(loss, loss_garbage)
    garbage["action"][:, 2] = 50.0  # a valid step does count
    torch.manual_seed(0)
    assert not torch.allclose(policy.forward(garbage)[0], loss)


def test_select_action_queries_once_per_n_action_steps_and_reset_clears_the_queue():
    policy = small_policy(n_action_steps=3).eval()
    calls = []
    original = policy.predict_action_chunk

    def counting(batch, **kw):
        calls.append(1)
        return original(batch, **kw)

    policy.predict_action_chunk = counting
    obs = observation()
    actions = [policy.select_action(obs) for _ in range(7)]
    assert len(calls) == 3 and actions[0].shape == (2, 12)
    policy.reset()
    policy.select_action(obs)
    assert len(calls) == 4


def test_select_action_executes_the_chunk_prefix_in_order():
    policy = small_policy(n_action_steps=4).eval()
    obs = observation()
    torch.manual_seed(0)
    chunk = policy.predict_action_chunk(obs)
    policy.reset()
    torch.manual_seed(0)
    executed = torch.stack([policy.select_action(obs) for _ in range(4)], dim=1)
    torch.testing.assert_close(executed, chunk[:, :4])


def test_shift_gamma_negative_advances_positive_delays_with_edge_padding():
    gamma = torch.tensor([[0.0, 0.1, 0.2, 0.3]])
    assert torch.equal(shift_gamma(gamma, -1), torch.tensor([[0.1, 0.2, 0.3, 0.3]]))
    assert torch.equal(shift_gamma(gamma, 2), torch.tensor([[0.0, 0.0, 0.0, 0.1]]))
    assert torch.equal(shift_gamma(gamma, 9), torch.zeros(1, 4))


def test_gamma_shift_moves_gamma_hat_and_leaves_the_eef_chunk_unchanged():
    policy = small_policy().eval()
    obs = observation()
    torch.manual_seed(0)
    base = policy.predict_action_chunk(obs)
    gamma = policy.last_gamma_chunk
    policy.config.gamma_shift = 3
    torch.manual_seed(0)
    shifted = policy.predict_action_chunk(obs)
    assert torch.equal(base[..., :EEF_DIMS], shifted[..., :EEF_DIMS])
    torch.testing.assert_close(policy.last_gamma_chunk, shift_gamma(gamma, 3))
    assert not torch.equal(base[..., EEF_DIMS:], shifted[..., EEF_DIMS:])  # the decoder saw the shift


def test_last_gamma_chunk_is_a_new_batch_by_horizon_tensor_per_query():
    policy = small_policy(n_action_steps=2).eval()
    obs = observation()
    policy.select_action(obs)
    first = policy.last_gamma_chunk
    policy.select_action(obs)
    assert policy.last_gamma_chunk is first  # same query
    policy.select_action(obs)
    assert policy.last_gamma_chunk is not first and first.shape == (2, 8)
    assert ((first >= 0) & (first <= 1)).all()


def test_shift_gamma_delay_reads_the_executed_history_before_the_chunk():
    gamma = torch.tensor([[0.6, 0.7, 0.8, 0.9]])
    history = torch.tensor([[0.1, 0.2, 0.3]])
    assert torch.equal(shift_gamma(gamma, 2, history), torch.tensor([[0.2, 0.3, 0.6, 0.7]]))
    assert torch.equal(shift_gamma(gamma, 9, history), torch.full((1, 4), 0.1))  # before the first step


def test_gamma_delay_longer_than_the_horizon_uses_the_gamma_predicted_for_earlier_steps():
    """Query 1 at t = 0 executes 6 steps; query 2 at t = 6 with a delay of 9 sees γ̂ predicted for
    t − 9 = −3 .. 4: the first chunk's unshifted values (edge-padded before t = 0)."""
    policy = small_policy(gamma_shift=9).eval()
    obs = observation()
    policy.reset()
    policy.select_action(obs)
    first_raw = policy._raw_gamma.clone()
    for _ in range(6):
        policy.select_action(obs)
    used = policy.last_gamma_chunk
    torch.testing.assert_close(used[:, 3:8], first_raw[:, 0:5])
    torch.testing.assert_close(used[:, :3], first_raw[:, :1].expand(-1, 3))
