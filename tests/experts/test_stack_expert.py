"""The Stack expert's release and recovery: the hand backs off while it opens, so the thumb does not push
cubeA off cubeB, and it goes back for cubeA when it lost it (dropped in the carry, or fallen off cubeB after
the release). Which seeds need each differs between machines (MuJoCo's float paths), hence several
per test."""

import pytest

from lerobot_index.experts.episodes import make_expert_env, run_expert_episode
from lerobot_index.experts.pinch import PinchParams, StackExpert

PUSHED_OFF_SEEDS = (24, 25, 31, 38, 39)
"""Seeds whose cubeA, set down centred on cubeB, was pushed off it by the thumb when the hand opened in place
(measured on seeds 0-99: 10 such seeds stack with the back-off, 4 others fall that stacked without it)."""
FELL_OFF_CUBEB_SEEDS = (1, 34, 46)
"""Seeds (open hand) whose cubeA fell off cubeB after the release and stacked on the second try (measured)."""
DROPPED_IN_CARRY_SEEDS = (5, 11, 49)
"""Seeds whose cubeA was down on the table again when the carry began and stacked on the next try."""


@pytest.fixture(scope="module")
def stack_env():
    env = make_expert_env("Stack")
    yield env
    env.close()


def _a_seed_fails_without_and_stacks_with(env, monkeypatch, seeds, name, value) -> bool:
    """Some seed of `seeds` fails with `StackExpert.<name>` set to `value` and stacks without that change."""
    for seed in seeds:
        with monkeypatch.context() as patch:
            patch.setattr(StackExpert, name, value)
            without = run_expert_episode(env, seed)
        if not without.success and run_expert_episode(env, seed).success:
            return True
    return False


@pytest.mark.slow
def test_backing_off_while_the_hand_opens_keeps_a_cube_the_thumb_pushed_off_on_cubeb(stack_env, monkeypatch):
    monkeypatch.setattr(StackExpert, "max_restacks", 0)  # one try each: the release alone decides
    assert _a_seed_fails_without_and_stacks_with(
        stack_env, monkeypatch, PUSHED_OFF_SEEDS, "release_backoff", 0.0
    ), f"no seed of {PUSHED_OFF_SEEDS} that fell with the hand opening in place stacked backing off"


@pytest.mark.slow
def test_a_cube_that_fell_off_cubeb_after_the_release_is_stacked_again(stack_env, monkeypatch):
    assert _a_seed_fails_without_and_stacks_with(
        stack_env, monkeypatch, FELL_OFF_CUBEB_SEEDS, "max_restacks", 0
    ), f"no seed of {FELL_OFF_CUBEB_SEEDS} that failed without the re-stack stacked with it"


@pytest.mark.slow
def test_a_cube_dropped_in_the_carry_is_picked_up_again(stack_env, monkeypatch):
    monkeypatch.setattr(StackExpert, "max_restacks", 0)  # else the re-stack would go back for it later
    assert _a_seed_fails_without_and_stacks_with(
        stack_env, monkeypatch, DROPPED_IN_CARRY_SEEDS, "dropped", lambda self: False
    ), f"no seed of {DROPPED_IN_CARRY_SEEDS} that failed with the drop unnoticed stacked with it"


def test_a_cube_below_cubeb_top_counts_as_dropped_until_the_regrasps_are_used_up(stack_env):
    stack_env.reset(seed=0)
    expert = StackExpert(stack_env.sim, PinchParams())
    assert expert.dropped()  # at reset cubeA rests on the table, its centre below cubeB's top
    expert.retries = expert.max_retries
    assert not expert.dropped()
