"""robosuite's `demo.hdf5` format, written exactly as its `collect_human_demonstrations.py` does, appendable.

Layout: group `data` with attributes `date`, `time`, `repository_version`, `env`, `env_info` (JSON of the
`suite.make` kwargs, controller configs included: the file alone recreates the env); `data/demo_N`
(1-based) with attribute `model_file` (MJCF XML) and datasets `states` (flattened MuJoCo states) and
`actions` (robosuite's action vector as passed to `env.step`). Extra facts go in attributes robosuite's
tools ignore: per demo `index_seed`, `index_success`, `index_params`; on `data`, `index_attempted_seeds` and
`index_successes`, the collection's bookkeeping for resuming.

Crash safety: each demo is written, flushed, then marked complete (`num_samples`, last); a group without
the mark is an interrupted write and is removed when the file is reopened.
"""

from __future__ import annotations

import datetime
import json
from pathlib import Path

import h5py
import numpy as np

from lerobot_index.experts.episodes import EpisodeRecording

COMPLETE_MARK = "num_samples"


RENDER_KWARGS = (
    "has_renderer",
    "has_offscreen_renderer",
    "use_camera_obs",
    "camera_names",
    "camera_heights",
    "camera_widths",
    "render_camera",
)
"""The player's choice, not the recording's: left out of env_info, as robosuite's collector does."""


def env_info_json(env_name: str, env_kwargs: dict) -> str:
    """robosuite's `env_info`: `suite.make(**env_info)` rebuilds the env (control_freq and controller
    configs included; rendering options left to the player)."""
    info = {"env_name": env_name, **{k: v for k, v in env_kwargs.items() if k not in RENDER_KWARGS}}
    return json.dumps(info, default=lambda o: o.tolist() if isinstance(o, np.ndarray) else str(o))


def count_demos(path: str | Path) -> int:
    """The complete demos in a robosuite demo file (one interrupted mid-write is not)."""
    with h5py.File(path, "r") as f:
        return sum(COMPLETE_MARK in demo.attrs for demo in f.get("data", {}).values())


class DemoFile:
    """An open robosuite demo file that episodes are appended to."""

    def __init__(self, path: str | Path, env_name: str, env_kwargs: dict, ready_hand: bool = False):
        import robosuite

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.file = h5py.File(self.path, "a")
        data = self.file.require_group("data")
        info = env_info_json(env_name, env_kwargs)
        if "env" in data.attrs:
            if data.attrs["env"] != env_name or json.loads(data.attrs["env_info"]) != json.loads(info):
                raise ValueError(f"{self.path}: holds demos of another env configuration; use a new file")
            # the wrapper's reset, not robosuite's kwargs: demos of both starts must not share a file
            if bool(data.attrs.get("index_ready_hand", False)) != ready_hand:
                raise ValueError(
                    f"{self.path}: its demos start with ready_hand={not ready_hand}; use a new file"
                )
        else:
            now = datetime.datetime.now()
            data.attrs["date"] = f"{now.month}-{now.day}-{now.year}"
            data.attrs["time"] = f"{now.hour}:{now.minute}:{now.second}"
            data.attrs["repository_version"] = robosuite.__version__
            data.attrs["env"] = env_name
            data.attrs["env_info"] = info
            data.attrs["index_attempted_seeds"] = np.zeros(0, dtype=np.int64)
            data.attrs["index_successes"] = 0
            data.attrs["index_ready_hand"] = ready_hand
        self.data = data
        self._drop_incomplete()

    def _drop_incomplete(self) -> None:
        for name in list(self.data.keys()):
            if COMPLETE_MARK not in self.data[name].attrs:
                del self.data[name]  # interrupted mid-write: its seed is not in attempted_seeds either
        self.file.flush()

    @property
    def attempted_seeds(self) -> set[int]:
        """Seeds already run: the bookkeeping list plus every stored demo's seed (a kill between the
        demo's completion mark and the list update must not make the seed run twice)."""
        seeds = {int(s) for s in self.data.attrs["index_attempted_seeds"]}
        return seeds | {int(self.data[name].attrs["index_seed"]) for name in self.data}

    @property
    def success_rate(self) -> float | None:
        attempted = len(self.attempted_seeds)
        return self.num_demos / attempted if attempted else None

    @property
    def num_demos(self) -> int:
        return len(self.data.keys())

    def record(self, episode: EpisodeRecording) -> None:
        """Store a successful episode as the next demo_N; mark its seed attempted either way."""
        if episode.success:
            name = f"demo_{self.num_demos + 1}"
            grp = self.data.create_group(name)
            grp.attrs["model_file"] = episode.model_file
            grp.create_dataset("states", data=np.asarray(episode.states, dtype=np.float64))
            grp.create_dataset("actions", data=np.asarray(episode.actions, dtype=np.float64))
            grp.attrs["index_seed"] = episode.seed
            grp.attrs["index_success"] = True
            first = episode.first_success_step
            grp.attrs["index_first_success_step"] = -1 if first is None else first
            grp.attrs["index_params"] = json.dumps(episode.params)
            self.file.flush()
            grp.attrs[COMPLETE_MARK] = len(episode.actions)
        self.data.attrs["index_attempted_seeds"] = np.array(sorted(self.attempted_seeds | {episode.seed}))
        self.data.attrs["index_successes"] = self.num_demos
        self.data.attrs["index_success_rate"] = self.success_rate
        self.file.flush()

    def close(self) -> None:
        if self.file.id.valid:
            self.file.close()

    def __enter__(self) -> DemoFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
