"""The Stack expert's release: the hand backs off while it opens, so the thumb does not push cubeA off."""

import pytest

from lerobot_index.experts.episodes import make_expert_env, run_expert_episode
from lerobot_index.experts.pinch import StackExpert

PUSHED_OFF_SEEDS = (24, 25, 31, 38, 39)
"""Seeds whose cubeA, set down centred on cubeB, was pushed off it by the thumb when the hand opened in place
(measured on seeds 0-99: 10 such seeds stack with the back-off, 4 others fall that stacked without it). Which
seeds succeed differs between machines (MuJoCo's float paths), hence several."""


@pytest.fixture(scope="module")
def stack_env():
    env = make_expert_env("Stack")
    yield env
    env.close()


@pytest.mark.slow
def test_backing_off_while_the_hand_opens_keeps_a_cube_the_thumb_pushed_off_on_cubeb(stack_env, monkeypatch):
    monkeypatch.setattr(StackExpert, "max_restacks", 0)  # one try each: the release alone decides
    for seed in PUSHED_OFF_SEEDS:
        with monkeypatch.context() as patch:
            patch.setattr(StackExpert, "release_backoff", 0.0)
            in_place = run_expert_episode(stack_env, seed)
        if not in_place.success and run_expert_episode(stack_env, seed).success:
            return
    pytest.fail(f"no seed of {PUSHED_OFF_SEEDS} that fell with the hand opening in place stacked backing off")
