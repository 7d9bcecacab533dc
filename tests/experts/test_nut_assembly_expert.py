"""The scripted NutAssemblyRound expert's demo, replayed the way robosuite's player replays it."""

import pytest

from tests.experts.demo_replay import collect_and_replay

SUCCEEDING_SEED = 5
"""A seed whose scripted episode puts the nut on the peg (measured: 3 of seeds 0-49 do, 5, 26 and 46, as
benchmarks/results/experts.json records; re-checked 26 succeeds, 31 fails)."""


@pytest.fixture(scope="module")
def nut_replay(tmp_path_factory):
    return collect_and_replay("NutAssemblyRound", "fdh6", SUCCEEDING_SEED, tmp_path_factory.mktemp("demos"))


@pytest.mark.slow
def test_a_scripted_nut_assembly_demo_replays_every_recorded_configuration_exactly(nut_replay):
    summary, seed, errors = nut_replay.summary, nut_replay.seed, nut_replay.errors
    assert summary["demos"] == 1 and seed == SUCCEEDING_SEED  # the first seed tried succeeded
    assert errors.max() == 0.0  # 304 steps, bit-exact on the recording machine


@pytest.mark.slow
def test_a_scripted_nut_assembly_episode_replays_to_the_recorded_success(nut_replay):
    # it did not before the replay set OSC's nullspace posture to the recording's
    success = nut_replay.success
    assert success
