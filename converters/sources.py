"""Finding, opening and checking the HDF5 logs to convert, before anything is written.

Two formats, told apart by the `data` group's attributes:
- robosuite `demo.hdf5` (its `collect_human_demonstrations.py`, our experts): `env_info` (JSON of the
  `suite.make` kwargs), `data/demo_N/{states, actions}`, attribute `model_file`;
- robomimic: `env_args` (JSON `{env_name, env_kwargs, ...}`), `data/demo_i/{obs/<key>, actions}`, images
  already rendered in `obs/<camera>_image`.

Every check here reads one episode at a time (never a whole file) and turns what is wrong into a `Problem`
naming file, episode and field; a bad episode is skipped, a file that cannot be opened is skipped whole.
"""

from __future__ import annotations

import glob
import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
from lerobot_index.converters.problems import EpisodeError, Problem

ROBOSUITE = "robosuite"
ROBOMIMIC = "robomimic"
HDF5_SUFFIXES = (".hdf5", ".h5", ".he5")


def expand_inputs(inputs: list[str | Path]) -> list[Path]:
    """Files, directories (their HDF5 files, recursively) and globs -> sorted, de-duplicated paths."""
    found: list[Path] = []
    for item in inputs:
        text = str(item)
        if any(c in text for c in "*?["):
            matches = sorted(Path(p) for p in glob.glob(text, recursive=True))
            if not matches:
                raise FileNotFoundError(f"input glob {text!r} matches nothing")
            found += [m for m in matches if m.is_file()]
        elif Path(text).is_dir():
            found += sorted(p for p in Path(text).rglob("*") if p.suffix in HDF5_SUFFIXES and p.is_file())
        elif Path(text).exists():
            found.append(Path(text))
        else:
            raise FileNotFoundError(f"input {text!r} does not exist")
    unique = list(dict.fromkeys(p.resolve() for p in found))
    if not unique:
        raise FileNotFoundError(f"no HDF5 files found in {[str(i) for i in inputs]}")
    return unique


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            digest.update(block)
    return digest.hexdigest()


def demo_sort_key(name: str) -> tuple:
    """demo_2 before demo_10 (robosuite numbers demos from 1, robomimic from 0)."""
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name))


@dataclass
class SourceFile:
    """One input file that opened: its format, the env it was recorded in and its demo names."""

    path: Path
    kind: str
    env_name: str
    env_kwargs: dict
    """robosuite: `env_info` minus `env_name`; robomimic: `env_args["env_kwargs"]`."""
    demos: list[str]
    sha256: str
    attrs: dict = field(default_factory=dict)
    """The `data` group's other attributes (date, repository_version, ...), for provenance."""


def open_source(path: Path) -> tuple[SourceFile | None, Problem | None]:
    """Open and identify one file; (None, problem) when it is not a readable robosuite/robomimic HDF5."""
    name = str(path)
    try:
        f = h5py.File(path, "r")
    except OSError as err:  # truncated, not HDF5, unreadable
        return None, Problem(name, None, None, f"cannot be opened as HDF5 ({err})")
    with f:
        if "data" not in f:
            return None, Problem(name, None, "data", "no 'data' group: not a robosuite/robomimic demo file")
        data = f["data"]
        attrs = {k: _attr(v) for k, v in data.attrs.items()}
        try:
            if "env_info" in data.attrs:
                kind = ROBOSUITE
                info = json.loads(data.attrs["env_info"])
                env_name = data.attrs.get("env", info.get("env_name"))
                kwargs = {k: v for k, v in info.items() if k != "env_name"}
            elif "env_args" in data.attrs:
                kind = ROBOMIMIC
                args = json.loads(data.attrs["env_args"])
                env_name = args["env_name"]
                kwargs = {k: v for k, v in args.get("env_kwargs", {}).items() if k != "env_name"}
            else:
                return None, Problem(
                    name, None, "data", "neither attribute 'env_info' (robosuite) nor 'env_args' (robomimic)"
                )
        except (json.JSONDecodeError, KeyError, TypeError) as err:
            field_name = "env_info" if "env_info" in data.attrs else "env_args"
            return None, Problem(name, None, f"data.attrs['{field_name}']", f"invalid JSON ({err})")
        if not env_name:
            return None, Problem(name, None, "data.attrs['env']", "env name missing")
        demos = sorted((k for k in data if isinstance(data[k], h5py.Group)), key=demo_sort_key)
    return SourceFile(path, kind, str(env_name), kwargs, demos, file_sha256(path), attrs), None


def _attr(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_numeric(group: h5py.Group, key: str, ndim: int) -> np.ndarray:
    """A finite float array of `ndim` dims from `group[key]`, or EpisodeError naming `key`."""
    if key not in group:
        raise EpisodeError(key, "missing")
    dset = group[key]
    if not isinstance(dset, h5py.Dataset):
        raise EpisodeError(key, "is a group, not a dataset")
    try:
        values = dset[()]
    except OSError as err:  # a damaged chunk inside an otherwise readable file
        raise EpisodeError(key, f"unreadable ({err})") from err
    if values.dtype.kind not in "fiu":
        raise EpisodeError(key, f"dtype {values.dtype} is not numeric")
    if values.ndim != ndim:
        raise EpisodeError(key, f"has shape {values.shape}, expected {ndim} dimensions")
    values = values.astype(np.float64)
    bad = ~np.isfinite(values)
    if bad.any():
        rows = np.unique(np.nonzero(bad)[0])
        raise EpisodeError(key, f"NaN/Inf in {len(rows)} rows (first at step {int(rows[0])})")
    return values


def check_range(actions: np.ndarray, low: np.ndarray, high: np.ndarray, key: str = "actions") -> None:
    """Every action component within the recording controller's input range."""
    tol = 1e-6
    over = (actions < low - tol) | (actions > high + tol)
    if over.any():
        step, dim = (int(i) for i in np.argwhere(over)[0])
        raise EpisodeError(
            key,
            f"{int(over.any(axis=1).sum())} steps outside the controller's input range (first: step {step}, "
            f"dim {dim} = {actions[step, dim]:.4g}, range [{low[dim]:.4g}, {high[dim]:.4g}])",
        )


def check_lengths(named: dict[str, int]) -> int:
    """All per-step arrays of an episode share one length (> 0); returns it."""
    lengths = set(named.values())
    if len(lengths) != 1:
        raise EpisodeError(
            "/".join(named), "lengths differ: " + ", ".join(f"{k}={v}" for k, v in named.items())
        )
    length = lengths.pop()
    if length == 0:
        raise EpisodeError("/".join(named), "episode is empty")
    return length


def parse_episode_selection(text: str | None) -> list[int] | None:
    """`--episodes`: "0,3,5" or "0:10" (0-based positions in the ordered list of all input episodes)."""
    if not text:
        return None
    chosen: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if ":" in part:
            lo, hi = (int(x) for x in part.split(":"))
            chosen += list(range(lo, hi))
        elif part:
            chosen.append(int(part))
    return sorted(set(chosen))
