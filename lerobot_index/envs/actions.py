"""The contract's 12-D physical action <-> robosuite's action vector for the dexterous GR-1.

Physical action (data contract): `[Δx, Δy, Δz (m), rx, ry, rz (rad, axis-angle), q_hand (6, rad)]`, the EEF
deltas in the base frame `robot0_base`; the rotation delta is applied on the left, R_new = exp([r]) R_now,
as robosuite's delta OSC does. robosuite's vector: the right arm's OSC input in [-1, 1], which the
controller scales by `output_max` (0.05 m, 0.5 rad per step in the BASIC config) and interprets in OSC's
tilted frame `robot0_right_center`; the hand's 6 actions in [-1, 1] over each joint's range.

Both directions need the rotation from the base frame to OSC's frame at that step (`DexSim.base_to_osc()`,
a function of the state), so recordings can be converted from their states alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_index.intent import HandModel

ACTION_DIM = 12
ACTION_NAMES = (
    "dx_m",
    "dy_m",
    "dz_m",
    "rx_rad",
    "ry_rad",
    "rz_rad",
)


def action_names(hand: HandModel) -> list[str]:
    """Feature names of the 12-D action, units included (frame: robot0_base)."""
    return [*ACTION_NAMES, *(f"{j}_rad" for j in hand.joint_names)]


def state_names(hand: HandModel) -> list[str]:
    return ["x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad", *(f"{j}_rad" for j in hand.joint_names)]


@dataclass
class MappedAction:
    arm: np.ndarray
    """(6,) OSC input in [-1, 1] (clipped)."""
    hand: np.ndarray
    """(6,) hand action in [-1, 1] (clipped)."""
    clipped: int
    """Components out of range and clipped (arm: per-step limit in OSC space; hand: joint range)."""


class ActionMapper:
    """Maps physical actions to robosuite's arm/hand slices and back, for one hand and controller config."""

    def __init__(self, hand: HandModel, output_max: np.ndarray):
        self.hand = hand
        self.output_max = np.asarray(output_max, dtype=np.float64).reshape(6)

    @classmethod
    def from_controller_config(
        cls, hand: HandModel, composite_config: dict, arm: str = "right"
    ) -> ActionMapper:
        part = composite_config["body_parts"][arm]
        if part.get("type") != "OSC_POSE" or part.get("input_type", "delta") != "delta":
            raise ValueError(
                f"arm '{arm}' uses {part.get('type')} with input_type={part.get('input_type')}; the mapping "
                "needs a delta OSC_POSE controller (derive deltas from states for absolute recordings)"
            )
        in_max, in_min = np.broadcast_to(part["input_max"], 6), np.broadcast_to(part["input_min"], 6)
        if not (np.allclose(in_max, 1.0) and np.allclose(in_min, -1.0)):
            raise ValueError(f"arm '{arm}': input range {in_min}..{in_max} is not [-1, 1]")
        return cls(hand, np.broadcast_to(part["output_max"], 6))

    @staticmethod
    def validate(action: np.ndarray) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (ACTION_DIM,):
            raise ValueError(
                f"action must have shape ({ACTION_DIM},) [Δpos m, Δrot rad, 6 hand rad]; got {action.shape}"
            )
        if not np.isfinite(action).all():
            bad = [i for i in range(ACTION_DIM) if not np.isfinite(action[i])]
            raise ValueError(f"action holds NaN/Inf at dims {bad}: {action.tolist()}")
        return action

    def to_robosuite(self, action: np.ndarray, base_to_osc: np.ndarray) -> MappedAction:
        """Physical 12-D action -> (arm OSC input, hand input), both clipped to [-1, 1], with a clip count."""
        action = self.validate(action)
        arm = np.concatenate([base_to_osc @ action[:3], base_to_osc @ action[3:6]]) / self.output_max
        # Per-component clipping in OSC space, as robosuite's controller would do it anyway.
        arm_over = np.abs(arm) > 1.0 + 1e-9
        lo, hi = self.hand.joint_limits.T
        hand_over = (action[6:] < lo - 1e-9) | (action[6:] > hi + 1e-9)
        hand = self.hand.joints_to_normalized(np.clip(action[6:], lo, hi))
        return MappedAction(
            np.clip(arm, -1.0, 1.0), np.clip(hand, -1.0, 1.0), int(arm_over.sum() + hand_over.sum())
        )

    def from_robosuite(self, arm: np.ndarray, hand: np.ndarray, base_to_osc: np.ndarray) -> np.ndarray:
        """robosuite's (arm OSC input, hand input) -> physical 12-D action, as the controller applies it."""
        scaled = np.clip(np.asarray(arm, dtype=np.float64), -1.0, 1.0) * self.output_max
        osc_to_base = base_to_osc.T
        q = self.hand.normalized_to_joints(np.clip(np.asarray(hand, dtype=np.float64), -1.0, 1.0))
        return np.concatenate([osc_to_base @ scaled[:3], osc_to_base @ scaled[3:], q]).astype(np.float32)
