"""Cartesian servo of the grip site in the base frame: PI on position, P on orientation, per-step caps.

Outputs the EEF part of the contract's physical action (Δp in m, Δr axis-angle in rad, base frame, left-
multiplied). robosuite's delta OSC re-targets from the achieved pose each step and realises only part of
each delta, so the integral term (active only near the target) removes the steady offset at contact.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass
class PoseServo:
    kp: float = 1.0
    ki: float = 0.2
    integral_zone: float = 0.03
    """Integrate the position error only within this distance (m) of the target."""
    integral_limit: float = 0.1
    max_step: float = 0.03
    """Cap on |Δp| per control step (m): sets the approach speed."""
    max_rot_step: float = 0.5
    """Cap on each Δr component per step (rad)."""
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def reset_integral(self) -> None:
        self.integral = np.zeros(3)

    def command(
        self, pos: np.ndarray, rot: np.ndarray, target_pos: np.ndarray, target_rot: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """(6-D EEF delta, position error norm) driving (pos, rot) toward (target_pos, target_rot)."""
        err = target_pos - pos
        dist = float(np.linalg.norm(err))
        if dist < self.integral_zone:
            self.integral = np.clip(self.integral + err, -self.integral_limit, self.integral_limit)
        dp = self.kp * err + self.ki * self.integral
        norm = np.linalg.norm(dp)
        if norm > self.max_step:
            dp *= self.max_step / norm
        dr = np.clip(
            Rotation.from_matrix(target_rot @ rot.T).as_rotvec(), -self.max_rot_step, self.max_rot_step
        )
        return np.concatenate([dp, dr]), dist
