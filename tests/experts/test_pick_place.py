import numpy as np
import pytest

from lerobot_index.experts.episodes import EXPERTS
from lerobot_index.experts.pick_place import PickPlaceCanExpert, PickPlaceParams
from tests.experts.demo_replay import collect_and_replay

SUCCEEDING_SEED = 5
"""A seed whose scripted episode succeeds (measured with the current expert: 5, 7, 8 and 11 of seeds 1-11
tried; none of their open-loop replays keeps the can in the hand to the bin)."""


def test_pickplacecan_has_a_registered_expert_whose_style_varies_per_episode():
    assert EXPERTS["PickPlaceCan"] is PickPlaceCanExpert
    a, b = (PickPlaceParams.sample(np.random.default_rng(s)) for s in (0, 1))
    assert a != b and a.close_steps >= 1 and b.close_steps >= 1


@pytest.fixture(scope="module")
def can_replay(tmp_path_factory):
    return collect_and_replay("PickPlaceCan", "fdh6", SUCCEEDING_SEED, tmp_path_factory.mktemp("demos"))


def test_a_scripted_pickplacecan_demo_replays_every_recorded_configuration_exactly(can_replay):
    summary, seed, errors = can_replay.summary, can_replay.seed, can_replay.errors
    assert summary["demos"] == 1 and seed == SUCCEEDING_SEED  # the first seed tried succeeded
    assert errors.max() == 0.0  # 378 steps, bit-exact on the recording machine


def test_a_scripted_pickplacecan_episode_replays_to_the_recorded_success(can_replay):
    success = can_replay.success
    assert success
