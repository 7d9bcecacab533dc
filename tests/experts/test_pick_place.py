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


def test_a_scripted_pickplacecan_demo_replays_from_its_recorded_state_with_bounded_drift(can_replay):
    summary, seed, errors = can_replay.summary, can_replay.seed, can_replay.errors
    assert summary["demos"] == 1 and seed == SUCCEEDING_SEED  # the first seed tried succeeded
    assert errors[0] == 0.0  # the first state is set exactly
    # open-loop replay drifts (MuJoCo's warm start is not in the flattened state): measured median
    # configuration error 0.095 over the 378 steps (max 1.5, once the replayed can has fallen)
    assert np.median(errors) < 0.15


@pytest.mark.xfail(
    strict=True,
    reason="open-loop replay drops the loosely held can (measured on seeds 5, 7, 8, 11): the drift of the "
    "replay changes how the can tilts in the top pinch",
)
def test_a_scripted_pickplacecan_episode_replays_to_the_recorded_success(can_replay):
    success = can_replay.success
    assert success
