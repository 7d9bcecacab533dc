"""`lerobot-train` as a resumable pipeline step (used by `lerobot-index demo` and `compare`)."""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

logger = logging.getLogger(__name__)


def last_checkpoint(train_dir: Path) -> Path:
    """The `pretrained_model/` folder of the last checkpoint lerobot-train wrote under `train_dir`."""
    return Path(train_dir) / "checkpoints" / "last" / "pretrained_model"


def lerobot_train(output_dir: Path, flags: list[str]) -> list[str]:
    """lerobot-train as a user runs it (its own logging shows progress); resumes an interrupted run from
    its last checkpoint. Returns the command that ran."""
    binary = Path(sys.executable).parent / "lerobot-train"
    last = last_checkpoint(output_dir)
    if (last / "train_config.json").is_file():
        command = [str(binary), f"--config_path={last / 'train_config.json'}", "--resume=true"]
    else:
        if output_dir.exists():  # started but no checkpoint yet: lerobot-train refuses an existing dir
            shutil.rmtree(output_dir)
        command = [str(binary), *flags, f"--output_dir={output_dir}"]
    run_tool(command)
    return command


def run_tool(command: list[str]) -> None:
    """A console script of the pipeline (lerobot-train, lerobot-index ...), offline, its output shown."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    logger.info("running %s", " ".join(command))
    subprocess.run(command, check=True, env=env)
