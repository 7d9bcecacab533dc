"""The part writer keeps every camera frame when LeRobot's streaming encoder falls behind the renderer."""

from __future__ import annotations

import time

import av
import numpy as np
from lerobot.datasets import video_utils
from lerobot.utils.constants import OBS_STATE
from lerobot_index.converters.writer import contract_features, write_part
from PIL import Image

from lerobot_index.features import HAND_HISTORY_KEY
from lerobot_index.intent import get_hand_model

FRAMES = 45
"""More than LeRobot's default encoder queue (30 frames), which drops a frame whenever it is full (measured:
with that queue this part kept 38 of 45 frames)."""
ENCODE_DELAY_S = 0.15
"""Per-frame delay of the starved encoder thread (LeRobot, by default, waits 0.1 s for queue room, then
drops the frame)."""


def _numeric(length: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {
        OBS_STATE: rng.normal(size=(length, 12)).astype(np.float32),
        HAND_HISTORY_KEY: rng.normal(size=(length, 18)).astype(np.float32),
        "action": rng.normal(size=(length, 12)).astype(np.float32),
    }


def _frames(length: int):
    rng = np.random.default_rng(1)
    for _ in range(length):
        yield {"wrist": rng.integers(0, 256, size=(32, 32, 3), dtype=np.uint8)}


class _SlowPIL:
    """PIL's `Image` as LeRobot's encoder thread sees it, converting each frame ENCODE_DELAY_S slower."""

    @staticmethod
    def fromarray(array):
        time.sleep(ENCODE_DELAY_S)
        return Image.fromarray(array)


def test_a_starved_encoder_thread_loses_no_frame(tmp_path, monkeypatch):
    monkeypatch.setattr(video_utils, "Image", _SlowPIL)
    features = contract_features(get_hand_model("fdh6"), {"wrist": (32, 32, 3)})
    part = tmp_path / "part-0"
    write_part(part, "local/starved", 30, features, "GR1", "lift", _numeric(FRAMES), _frames(FRAMES))
    (video,) = part.glob("videos/**/*.mp4")
    with av.open(str(video)) as container:
        decoded = sum(1 for _ in container.decode(video=0))
    assert decoded == FRAMES
