"""Hand pre-shapes, grasp poses and closing profiles of the scripted experts, in robosuite's [-1, 1] hand
action (pinky, ring, middle, index, thumb bend, thumb rotation), converted to radians at the action.

Why these poses: with the thumb rotated to oppose (+1), the FDH-6 aperture falls as the fingers close only
until the fingertips pass the thumb tip (the turning point, near finger closure 0 for thumb bend 0.5);
past it the aperture grows again. A grasp command at the turning point squeezes the object through the
low-gain position actuators while the commanded aperture still falls monotonically from the pre-shape, so
the γ of the commanded hand carries the closing timing (0 at the pre-shape, 1 at the grasp pose).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

PROFILES: dict[str, Callable[[float], float]] = {
    "linear": lambda s: s,
    "ease_in": lambda s: s * s,
    "ease_out": lambda s: 1.0 - (1.0 - s) ** 2,
    "smoothstep": lambda s: s * s * (3.0 - 2.0 * s),
}


def hand_pose(fingers: float, thumb_bend: float, thumb_rotation: float = 1.0) -> np.ndarray:
    return np.array([fingers] * 4 + [thumb_bend, thumb_rotation])


def closing(pre: np.ndarray, grasp: np.ndarray, progress: float, profile: str) -> np.ndarray:
    """Hand action between the pre-shape (progress 0) and the grasp pose (1) along a named profile."""
    s = PROFILES[profile](float(np.clip(progress, 0.0, 1.0)))
    return pre + s * (grasp - pre)
