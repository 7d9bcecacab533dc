import h5py
import numpy as np

from lerobot_index.experts.collect import collect
from lerobot_index.experts.episodes import EXPERTS
from lerobot_index.experts.pick_place import PickPlaceCanExpert, PickPlaceParams
from lerobot_index.experts.replay import env_from_file, replay_actions

SUCCEEDING_SEED = 2
"""A seed whose scripted episode succeeds and whose replay reproduces it (measured; seed 1 succeeds too,
but its open-loop replay drifts into a drop: the can sits loosely in the hand)."""


def test_pickplacecan_has_a_registered_expert_whose_style_varies_per_episode():
    assert EXPERTS["PickPlaceCan"] is PickPlaceCanExpert
    a, b = (PickPlaceParams.sample(np.random.default_rng(s)) for s in (0, 1))
    assert a != b and a.close_steps >= 1 and b.close_steps >= 1


def test_a_scripted_pickplacecan_episode_replays_to_the_recorded_states_and_success(tmp_path):
    path = tmp_path / "can.hdf5"
    summary = collect("PickPlaceCan", "fdh6", episodes=1, out=path, seed=SUCCEEDING_SEED, progress=False)
    assert summary["demos"] == 1 and summary["attempted"] == 1
    with h5py.File(path) as f:
        demo = f["data"]["demo_1"]
        assert int(demo.attrs["index_seed"]) == SUCCEEDING_SEED
        env = env_from_file(f)
        errors, success = replay_actions(env, demo)
        env.close()
    assert errors[0] == 0.0  # the first state is set exactly
    assert success
    # open-loop replay drifts (MuJoCo's warm start is not in the flattened state; the errors include
    # velocities): measured max 2.83, median 0.152 over the 303 steps
    assert errors.max() < 4.0 and np.median(errors) < 0.3
