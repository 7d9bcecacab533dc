"""Reading and writing one planned episode: in a conversion worker, or in the converting process.

A reader is built once per file and settings and kept for the file's other episodes (building a robosuite
env is slow); `close_readers` frees them when a conversion ends.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from lerobot_index.converters.problems import EpisodeError, Problem
from lerobot_index.converters.sources import ROBOSUITE, SourceFile
from lerobot_index.converters.writer import hand_history, write_part

from lerobot_index.features import HAND_HISTORY_KEY, HAND_SLICE

logger = logging.getLogger(__name__)


@dataclass
class PlannedEpisode:
    index: int
    """Position in the ordered list of all input episodes (what `--episodes` selects)."""
    file: str
    demo: str
    kind: str
    task: str
    length: int


_READERS: dict = {}


def reader_for(
    kind: str, source: SourceFile, hand: str, cameras: dict, fovy: dict, image_size: int, hand_slice
):
    """The reader of one file: robosuite recordings are replayed; robomimic files too when they keep their
    simulator states and robosuite is installed, else they are read from their observations."""
    from lerobot_index.converters.robomimic_source import (
        RobomimicReader,
        RobomimicReplay,
        keeps_simulator_states,
    )
    from lerobot_index.converters.robosuite_replay import RobosuiteReplayer

    # A reader is built for one file and one set of settings: a later conversion of the same file in this
    # process (another call, other cameras) must not reuse it.
    key = (
        str(source.path),
        kind,
        hand,
        tuple(cameras.items()),
        tuple(fovy.items()),
        image_size,
        str(hand_slice),
    )
    if key not in _READERS:
        if kind == ROBOSUITE:
            _READERS[key] = RobosuiteReplayer(source, hand, cameras, image_size, fovy)
        elif keeps_simulator_states(str(source.path), source.demos) and robosuite_available():
            _READERS[key] = RobomimicReplay(source, hand, cameras)
        else:
            _READERS[key] = RobomimicReader(source, hand, cameras, hand_slice)
    return _READERS[key]


def robosuite_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("robosuite") is not None


def close_readers() -> None:
    """Close and forget every reader of this process (their simulators and files)."""
    for reader in _READERS.values():
        if hasattr(reader, "close"):
            reader.close()
    _READERS.clear()


def _episode_arrays(reader, kind: str, demo: h5py.Group, environment_state: str | None):
    """(observation.state, 12-D action, environment state or None, frame iterator) of one demo."""
    if kind == ROBOSUITE:
        states, actions = reader.read_demo(demo)
        reader.load(demo, states)
        obs_state, physical = reader.kinematics(states, actions)
        env_state = reader.object_states(states, environment_state) if environment_state else None
        return obs_state, physical, env_state, reader.frames(states)
    if hasattr(reader, "episode"):  # a robomimic file replayed from its states
        return reader.episode(demo, environment_state)
    data = reader.read_demo(demo)
    env_state = reader.object_states(demo, data["length"], environment_state) if environment_state else None
    return data["state"], data["action"], env_state, reader.frames(demo, data["images"], data["length"])


def convert_episode(job: dict, on_frame=None) -> dict:
    """Write one planned episode as a finished part; `{"ok": True, ...}` or `{"ok": False, "problem"}`."""
    ep = PlannedEpisode(**job["episode"])
    source = SourceFile(**{**job["source"], "path": Path(job["source"]["path"])})
    try:
        reader = reader_for(
            ep.kind,
            source,
            job["hand"],
            job["cameras"],
            job["camera_fovy"],
            job["image_size"],
            job["hand_slice"],
        )
        with h5py.File(ep.file, "r") as f:
            obs_state, action, env_state, frames = _episode_arrays(
                reader, ep.kind, f["data"][ep.demo], job["environment_state"]
            )
            numeric = {
                OBS_STATE: obs_state.astype(np.float32),
                HAND_HISTORY_KEY: hand_history(obs_state[:, HAND_SLICE]),
                ACTION: action.astype(np.float32),
            }
            if env_state is not None:
                expected = job["features"][OBS_ENV_STATE]["shape"][0]
                if env_state.shape[1] != expected:
                    raise EpisodeError(
                        "states" if ep.kind == ROBOSUITE else "obs/object",
                        f"{env_state.shape[1]} environment-state values; the dataset's first episode has "
                        f"{expected}",
                    )
                numeric[OBS_ENV_STATE] = env_state
            summary = write_part(
                Path(job["part_dir"]),
                job["repo_id"],
                job["fps"],
                job["features"],
                job["robot_type"],
                ep.task,
                numeric,
                frames,
                on_frame,
            )
    except EpisodeError as err:
        return {"ok": False, "problem": Problem(ep.file, ep.demo, err.field, err.reason).to_dict()}
    except Exception as err:  # anything else this episode hit must not cost the others their conversion
        logger.debug("episode %s [%s] failed", ep.file, ep.demo, exc_info=True)
        reason = f"could not be converted ({type(err).__name__}: {err})"
        return {"ok": False, "problem": Problem(ep.file, ep.demo, None, reason).to_dict()}
    return {"ok": True, "index": ep.index, **summary}


def init_worker() -> None:
    """Set up a conversion worker process."""
    import torch

    torch.set_num_threads(1)  # workers share the cores: one BLAS thread each
