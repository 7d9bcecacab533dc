"""Shared inputs of the converter tests: two scripted Lift demos, stored as if recorded on another machine,
and their conversion."""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

import h5py
import pytest
from lerobot_index.converters.convert import ConvertOptions, convert

from lerobot_index.experts.collect import collect

FOREIGN_ROBOSUITE = "/home/alice/miniconda3/envs/teleop/lib/python3.10/site-packages/robosuite"
IMAGE_SIZE = 64


def foreign_asset_paths(path: Path) -> None:
    """Rewrite every demo's model_file asset paths to another machine's robosuite install."""
    with h5py.File(path, "a") as f:
        for demo in f["data"].values():
            xml = demo.attrs["model_file"]
            demo.attrs["model_file"] = re.sub(r'file="[^"]*/robosuite/', f'file="{FOREIGN_ROBOSUITE}/', xml)


def add_unloadable_demo(path: Path, name: str = "demo_3") -> None:
    """Add a demo that passes the checks (its arrays are fine) but whose model MuJoCo cannot load, so it
    fails while its part is written. Its hand closes fully throughout, which would move γ's bounds if it
    were calibrated on."""
    with h5py.File(path, "a") as f:
        demo = f["data"].create_group(name)
        demo.attrs["model_file"] = "<mujoco><worldbody><body name='broken'"
        demo["states"] = f["data/demo_1/states"][()]
        actions = f["data/demo_1/actions"][()]
        actions[:, -12:] = 1.0
        demo["actions"] = actions


def convert_cli(inputs: list, root: Path, *extra: str) -> list[str]:
    """`lerobot-index convert` of `inputs` into `root` with the tests' image size and aperture."""
    return [
        sys.executable,
        "-m",
        "lerobot_index.cli",
        "convert",
        *map(str, inputs),
        "--repo-id",
        "local/lift",
        "--root",
        str(root),
        "--image-size",
        str(IMAGE_SIZE),
        "--aperture",
        "signed",
        *extra,
    ]


def options(root: Path, **kw) -> ConvertOptions:
    return ConvertOptions(
        repo_id="local/lift", root=root, image_size=IMAGE_SIZE, aperture="signed", progress=False, **kw
    )


@pytest.fixture(scope="session")
def lift_demos(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "lift.hdf5"
    summary = collect("Lift", "fdh6", episodes=2, out=path, seed=0, progress=False)
    assert summary["demos"] == 2
    foreign_asset_paths(path)
    return path


@pytest.fixture(scope="session")
def converted(lift_demos, tmp_path_factory):
    root = tmp_path_factory.mktemp("converted") / "lift"
    return convert([lift_demos], options(root))


@pytest.fixture()
def demo_copy(lift_demos, tmp_path) -> Path:
    path = tmp_path / "lift_copy.hdf5"
    shutil.copy(lift_demos, path)
    return path
