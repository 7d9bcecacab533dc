"""Grasp intent γ from hand kinematics: hand models, batched fingertip FK, aperture, bounds, calibration.

The ground floor of the project: it imports neither the policy nor the envs. The processor step lives in
`lerobot_index.intent.processor` (it needs LeRobot's processor machinery, which is slow to import).
"""

from lerobot_index.intent.bounds import DEFAULT_HIGH_PERCENTILE, DEFAULT_LOW_PERCENTILE, IntentBounds
from lerobot_index.intent.calibration import ALL_TASKS, APERTURE_KEY, GAMMA_KEY, IntentCalibration
from lerobot_index.intent.hand_models import (
    FINGER_ORDER,
    HAND_SPECS,
    HandModel,
    HandSpec,
    aperture_from_fingertips,
    get_hand_model,
    list_hand_models,
)

__all__ = [
    "ALL_TASKS",
    "APERTURE_KEY",
    "DEFAULT_HIGH_PERCENTILE",
    "DEFAULT_LOW_PERCENTILE",
    "FINGER_ORDER",
    "GAMMA_KEY",
    "HAND_SPECS",
    "HandModel",
    "HandSpec",
    "IntentBounds",
    "IntentCalibration",
    "aperture_from_fingertips",
    "get_hand_model",
    "list_hand_models",
]
