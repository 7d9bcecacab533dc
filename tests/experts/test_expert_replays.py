"""Every scripted expert's demos replay: robosuite's playback reproduces the recorded states and success.

The recipe is robosuite's `playback_demonstrations_from_hdf5.py`: a fresh env from the file's `env_info`,
`reset_from_xml_string(model_file)`, `set_state_from_flattened(states[0])`, then the recorded actions
open-loop. On the machine that recorded it the replay is bit-exact (measured: zero configuration error at
every step for Lift with both hands, Stack, PickPlaceCan and NutAssemblyRound): the stored model is the
MJCF the sim was compiled from, and MuJoCo is deterministic. A demo replayed against another model (MuJoCo's
re-serialised XML, which robosuite's collector stores, recompiles with other masses: 4e-3 rad after one
step, the Stack cube dropped), first state or action mapping is off from the first steps.
"""

import pytest

from tests.experts.demo_replay import collect_and_replay

EXPERT_CASES = [
    pytest.param(("Lift", "inspire", 5), id="lift-inspire"),
    pytest.param(("Stack", "fdh6", 4), id="stack-fdh6", marks=pytest.mark.slow),
]


@pytest.fixture(scope="module", params=EXPERT_CASES)
def replay(request, tmp_path_factory):
    task, hand, seed = request.param
    demo = collect_and_replay(task, hand, seed, tmp_path_factory.mktemp("demos"))
    return demo.errors, demo.success


def test_the_replay_starts_exactly_at_the_recorded_first_state(replay):
    errors, _ = replay
    assert errors[0] == 0.0


def test_the_replay_reproduces_every_recorded_configuration_exactly(replay):
    errors, _ = replay
    assert errors.max() == 0.0


def test_the_replay_reproduces_the_recorded_success(replay):
    _, success = replay
    assert success
