"""Collect one scripted demo and replay it the way robosuite's player does: shared by the expert tests."""

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from lerobot_index.experts.collect import collect
from lerobot_index.experts.replay import env_from_file, replay_actions


@dataclass
class DemoReplay:
    summary: dict
    """`collect`'s summary of the one-demo file."""
    seed: int
    """The seed of the stored demo (the first of `seed, seed+1, ...` that succeeded)."""
    errors: np.ndarray
    """Max configuration error per replayed step (`replay_actions`)."""
    success: bool
    """robosuite's success at the end of the replay."""


def collect_and_replay(task: str, hand: str, seed: int, folder: Path) -> DemoReplay:
    path = folder / f"{task}_{hand}.hdf5"
    # Up to 10 seeds: contact-rich episodes differ between CPUs (MuJoCo's float paths), so the first
    # successful seed does too (Stack from seed 4: seed 4 on one machine, none of 4-6 on another).
    summary = collect(task, hand, episodes=1, out=path, seed=seed, progress=False, max_attempts=10)
    assert summary["demos"] == 1, f"no successful {task} demo from seed {seed} on"
    with h5py.File(path) as f:
        demo = f["data"]["demo_1"]
        env = env_from_file(f)
        try:
            errors, success = replay_actions(env, demo)
        finally:
            env.close()
        return DemoReplay(summary, int(demo.attrs["index_seed"]), errors, success)
