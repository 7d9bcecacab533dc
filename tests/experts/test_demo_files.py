import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from lerobot_index.envs.gym_env import RobosuiteDexEnv
from lerobot_index.experts.collect import collect
from lerobot_index.experts.demo_hdf5 import COMPLETE_MARK
from lerobot_index.experts.replay import env_from_file, replay_actions

CLI = Path(sys.executable).with_name("lerobot-index")


@pytest.fixture(scope="module")
def lift_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("demos") / "lift.hdf5"
    summary = collect("Lift", "fdh6", episodes=2, out=path, seed=0, progress=False)
    assert summary["demos"] == 2
    return path


def test_file_mirrors_robosuites_collector_schema(lift_file):
    with h5py.File(lift_file) as f:
        data = f["data"]
        assert {"date", "time", "repository_version", "env", "env_info"} <= set(data.attrs)
        info = json.loads(data.attrs["env_info"])
        assert info["env_name"] == data.attrs["env"] == "Lift" and info["robots"] == "GR1FixedLowerBody"
        assert (
            info["controller_configs"]["body_parts"]["right"]["type"] == "OSC_POSE"
            and info["control_freq"] == 30
        )
        assert sorted(data) == ["demo_1", "demo_2"]  # 1-based, contiguous
        for name in data:
            demo = data[name]
            assert demo.attrs["model_file"].lstrip().startswith("<mujoco")
            states, actions = demo["states"], demo["actions"]
            assert states.dtype == actions.dtype == np.float64
            assert len(states) == len(actions) and actions.shape[1] == 30 and states.ndim == 2
            assert np.isfinite(states[()]).all() and np.abs(actions[()]).max() <= 1.0


def test_replaying_the_recorded_actions_reproduces_states_and_success(lift_file):
    with h5py.File(lift_file) as f:
        env = env_from_file(f)
        for name in f["data"]:
            errors, success = replay_actions(env, f["data"][name])
            assert success
            assert errors.max() == 0.0  # every recorded configuration, bit-exact on the recording machine
        env.close()


def test_the_stored_model_compiles_to_the_simulated_model():
    import mujoco

    from lerobot_index.experts.episodes import make_expert_env, run_expert_episode

    env = make_expert_env("Stack")
    try:
        recording = run_expert_episode(env, seed=0, max_steps=1)
        simulated = env.sim.env.sim.model._model
        rebuilt = mujoco.MjModel.from_xml_string(recording.model_file)
        fields = ("body_mass", "body_inertia", "body_ipos", "dof_armature", "geom_friction")
        for name in fields:
            np.testing.assert_array_equal(getattr(rebuilt, name), getattr(simulated, name), err_msg=name)
    finally:
        env.close()


def test_resuming_adds_only_new_seeds(lift_file, tmp_path):
    path = tmp_path / "lift.hdf5"
    path.write_bytes(lift_file.read_bytes())
    with h5py.File(path, "a") as f:  # a demo whose write was interrupted: no completion mark
        f["data"].create_group("demo_3").create_dataset("states", data=np.zeros((2, 3)))
    with h5py.File(path) as f:
        before = {
            int(f["data"][n].attrs["index_seed"]) for n in f["data"] if COMPLETE_MARK in f["data"][n].attrs
        }
    collect("Lift", "fdh6", episodes=3, out=path, seed=0, progress=False)
    with h5py.File(path) as f:
        seeds = [int(f["data"][n].attrs["index_seed"]) for n in sorted(f["data"])]
        assert sorted(f["data"]) == ["demo_1", "demo_2", "demo_3"]
        assert len(set(seeds)) == 3 and before <= set(seeds)
        attempted = set(f["data"].attrs["index_attempted_seeds"].tolist())
        assert set(seeds) <= attempted and f["data"].attrs["index_successes"] == 3


def test_appending_demos_of_the_other_hand_start_is_refused(lift_file, tmp_path):
    path = tmp_path / "lift.hdf5"
    path.write_bytes(lift_file.read_bytes())
    with pytest.raises(ValueError, match="ready_hand=False"):
        collect("Lift", "fdh6", episodes=3, out=path, seed=0, progress=False, ready_hand=True)
    with h5py.File(path) as f:
        assert sorted(f["data"]) == ["demo_1", "demo_2"]  # nothing was added or lost


def test_ready_hand_demos_start_from_the_ready_hand_reset_and_replay_to_success(tmp_path):
    path = tmp_path / "ready.hdf5"
    summary = collect("Lift", "fdh6", episodes=1, out=path, seed=0, progress=False, ready_hand=True)
    assert summary["ready_hand"] and summary["demos"] == 1
    with h5py.File(path) as f:
        seed, first_state = int(f["data"]["demo_1"].attrs["index_seed"]), f["data"]["demo_1"]["states"][0]
    ready = RobosuiteDexEnv(task="Lift", use_cameras=False, episode_length=3, ready_hand=True)
    try:
        ready.reset(seed=seed)
        np.testing.assert_array_equal(first_state, ready.sim.env.sim.get_state().flatten())
    finally:
        ready.close()
    with h5py.File(path) as f:
        assert bool(f["data"].attrs["index_ready_hand"])
        env = env_from_file(f)
        errors, success = replay_actions(env, f["data"]["demo_1"])
        env.close()
    assert success and errors[0] == 0.0


@pytest.mark.slow
def test_a_killed_collection_resumes_without_duplicates_or_losses(tmp_path):
    path = tmp_path / "lift.hdf5"
    cmd = [str(CLI), "collect", "--task", "Lift", "--episodes", "3", "--out", str(path), "--seed", "10"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env={**os.environ})
    deadline = time.time() + 300
    while time.time() < deadline:
        time.sleep(0.5)
        try:
            with h5py.File(path, "r", locking=False) as f:
                if sum(COMPLETE_MARK in f["data"][n].attrs for n in f["data"]) >= 1:
                    break
        except (OSError, KeyError):
            continue
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert subprocess.run(cmd, capture_output=True, timeout=600).returncode == 0
    with h5py.File(path) as f:
        seeds = [int(f["data"][n].attrs["index_seed"]) for n in sorted(f["data"])]
        assert sorted(f["data"]) == ["demo_1", "demo_2", "demo_3"] and len(set(seeds)) == 3
        attempted = sorted(f["data"].attrs["index_attempted_seeds"].tolist())
        assert attempted == list(range(10, 10 + len(attempted)))  # nothing skipped, nothing twice


def test_commanded_signed_gamma_rises_monotonically_through_each_demos_closing_phase(lift_file):
    from lerobot_index.intent import IntentBounds, get_hand_model

    hand = get_hand_model("fdh6")
    with h5py.File(lift_file) as f:
        per_demo = [
            hand.aperture(hand.normalized_to_joints(f["data"][n]["actions"][:, 18:24]), "signed")
            for n in f["data"]
        ]
    bounds = IntentBounds.from_apertures(np.concatenate(per_demo))
    for d in per_demo:
        g = bounds.gamma(d)
        start, end = int(np.argmax(g > 0.02)), int(np.argmax(g > 0.98))
        assert g[0] < 0.15 and g.max() > 0.95 and end > start  # pre-shapes vary a little per demo
        assert np.all(np.diff(g[start : end + 1]) >= -1e-6)
