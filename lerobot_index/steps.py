"""Resumable pipeline steps, shared by `lerobot-index demo` and `lerobot-index compare`.

A step owns one folder. Running it writes `run.json` (what ran, when, on which commit, its summary) and,
once it has finished, a `.done` marker beside it: a rerun skips every step with a marker, so an interrupted
pipeline goes on where it stopped. A step without a marker is redone from scratch (a training step resumes
from its own last checkpoint, see `training.lerobot_train`).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
"""The clone's top folder when run from one (git provenance); site-packages otherwise."""
RECORD_FILE = "run.json"
DONE_MARKER = ".done"


@dataclass
class Step:
    folder: str
    """Relative to the pipeline's output folder; holds `.done` and `run.json`."""
    run: Callable[[Path], dict]
    """step folder -> what goes into its record: {"summary": ...} and, where it has them, the exact
    "commands" and the resolved "config"."""
    needs: tuple[str, ...] = ()
    """Folders of the steps whose outputs this one reads (the dataset, a checkpoint)."""
    present: Callable[[], bool] = lambda: True
    """Whether this step's outputs are still on disk: a finished step recorded elsewhere (a results store)
    has only its records here, and is redone only if a step that needs its outputs has to run."""


def is_done(out: Path, step: Step) -> bool:
    return (out / step.folder / DONE_MARKER).is_file()


def read_record(folder: Path) -> dict:
    return json.loads((folder / RECORD_FILE).read_text())


def run_step(out: Path, step: Step, commit: dict) -> dict:
    """Run `step` in `out / step.folder` and record it; returns the record. The marker of an earlier run is
    removed first, so an interrupted rerun is never taken for finished."""
    folder = out / step.folder
    folder.mkdir(parents=True, exist_ok=True)
    (folder / DONE_MARKER).unlink(missing_ok=True)
    record = {"step": step.folder, "git": commit, "started": now()}
    (folder / RECORD_FILE).write_text(json.dumps({**record, "status": "running"}, indent=2) + "\n")
    start = time.perf_counter()
    result = step.run(folder)
    record.update(result, ended=now(), wall_s=round(time.perf_counter() - start, 2), status="done")
    (folder / RECORD_FILE).write_text(json.dumps(record, indent=2) + "\n")
    (folder / DONE_MARKER).write_text(
        json.dumps({"wall_s": record["wall_s"], "ended": record["ended"]}) + "\n"
    )
    return record


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def hms(seconds: float) -> str:
    seconds = int(seconds)
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def git_commit() -> dict:
    """The commit and dirtiness of the package's checkout (None where it is not a git checkout)."""

    def git(*args: str) -> str | None:
        try:
            return subprocess.run(
                ["git", "-C", str(PACKAGE_ROOT), *args], capture_output=True, text=True, check=True
            ).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return None

    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": git("rev-parse", "HEAD"), "dirty": bool(status) if status is not None else None}


def machine() -> dict:
    import torch

    return {
        "host": platform.node(),
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
        "python": platform.python_version(),
        "torch": torch.__version__,
    }
