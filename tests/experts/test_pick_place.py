import numpy as np
import pytest

from lerobot_index.experts import pick_place
from lerobot_index.experts.episodes import EXPERTS, make_expert_env, run_expert_episode
from lerobot_index.experts.pick_place import PickPlaceCanExpert, PickPlaceParams
from tests.experts.demo_replay import collect_and_replay

SUCCEEDING_SEED = 2
"""A seed whose scripted episode succeeds with the current expert."""
HOOKED_SEEDS = (1, 14)
"""Seeds whose can stays hooked in the opened fingers when the hand rises straight up (measured on seeds 0-49:
1, 6, 8, 14, 17, 18, 19, 38, 46; backing off first, all but 19 and 38 succeed)."""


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
    assert errors.max() == 0.0  # bit-exact on the recording machine


def test_a_scripted_pickplacecan_episode_replays_to_the_recorded_success(can_replay):
    success = can_replay.success
    assert success


@pytest.fixture(scope="module")
def can_env():
    env = make_expert_env("PickPlaceCan")
    yield env
    env.close()


@pytest.mark.slow
def test_backing_off_before_rising_frees_a_can_left_hooked_in_the_fingers(can_env, monkeypatch):
    """Seeds 1 and 14: the opened fingers cannot uncurl past the can, and a retreat straight up carries it
    off (measured, 9 of seeds 0-49); backing off first lets the compartment's wall strip it off."""
    for seed in HOOKED_SEEDS:
        with monkeypatch.context() as patch:
            patch.setattr(pick_place, "STRIP_DISTANCE", 0.0)
            straight_up = run_expert_episode(can_env, seed)
            carried_off = can_env.sim.hand_object_contacts() > 0
        if carried_off:
            assert not straight_up.success
            assert run_expert_episode(can_env, seed).success
            return
    pytest.fail(f"no seed of {HOOKED_SEEDS} left the can hooked in the fingers: pick other seeds")


def test_the_descent_and_the_lowering_end_on_a_distance_not_on_their_step_caps(can_env, monkeypatch):
    """A phase that ends on its step cap is a clock the policy cannot observe: imitating it, a policy waits a
    random time in a state that does not change (a stalled descent, a stalled lowering)."""
    ended: dict[str, int] = {}
    goto = PickPlaceCanExpert.goto

    def record(expert, phase):
        ended.setdefault(expert.phase, expert.t_phase)
        goto(expert, phase)

    monkeypatch.setattr(PickPlaceCanExpert, "goto", record)
    assert run_expert_episode(can_env, SUCCEEDING_SEED).success
    caps = PickPlaceCanExpert.phase_caps
    assert ended["descend"] <= caps["descend"] and ended["lower"] <= caps["lower"], ended
    assert ended["settle"] < 15, ended  # two still steps once the fingers stop, not a counted wait
