"""Test-wide settings: offline hub, headless MuJoCo, the plugin imported (as lerobot CLIs do)."""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("TOKENIZERS_PARALLELISM", "false")

import lerobot_index  # noqa: F401  registers the project's LeRobot types
