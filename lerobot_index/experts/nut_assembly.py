"""Scripted NutAssemblyRound expert (GR-1 + dexterous hand): pinch the round nut's ring, put it on the peg.

Phases: pre (above the pinch point, wrist turned, hand pre-shaped) -> descend -> close -> settle -> lift ->
move (carry, wrist straightening) -> align (hole over the peg) -> lower (down the peg) -> release (once the
ring is around the peg) -> retreat. A nut that slips in the lift or falls on the way is gone back for (twice).
The per-episode style (`NutParams.sample`) varies the approach, speeds, pre-shape, closing timing/profile and
where on the ring the pinch goes.

Facts it relies on (robosuite 1.5.2, 30 Hz, torso pitch 0.85, waist yaw 0.3 for this task, base frame
`robot0_base`); the measurements behind them: `benchmarks/experts_history.md`.
- The round nut settles with its centre at z -0.12 (table top -0.13), x 0.435-0.44, y -0.225..-0.11, any
  yaw. Its handle is a 5 x 3.2 x 2 cm bar whose centre (the handle site, the reach point) sits 6 cm from the
  nut centre along the nut's x axis; the ring (inner radius 3.1 cm, outer 5.4 cm) leaves 3 cm of free
  handle. The nut weighs about 19 g.
- The round peg (radius 2 cm) stands at (0.78, -0.10), its top at z 0.0; 1.1 cm radial clearance in the
  hole. Success (robosuite's `on_peg`): nut centre within 3 cm of the peg axis in x and y, below z -0.08,
  and the grip site more than 4.2 cm from the nut centre.
- Waist yaw: with the default 0.6 the grip site stalls 3.5-6 cm short of pre-grasp targets at y -0.25..-0.36
  (right of the nut, where a turned wrist puts it); with 0.3 it reaches them within 4 mm, and still reaches
  the place targets (x 0.64-0.70, y -0.1..-0.2) in 200 steps. Hence `TaskSpec(torso_yaw=0.3)`.
- Wrist turn psi (palm-down orientation turned about the vertical) at the nut: to the right (+psi) reached
  within 3 degrees up to 75 (nut at y -0.12) or 60 (y -0.22); toward the midline only to about -30..-45,
  with 10-20 degrees of orientation error (the right shoulder roll is at its limit). Limits used: +70/-35.
- The pinch closes along the hand's forward axis (thumb under the palm, fingers curling back), so it takes
  a part about 3 cm across: the handle across its width, or the ring's wall (2.3 cm) radially. The ring is
  pinched: the wrist turns so that a point of the ring lies straight ahead of the hand, thumb in the hole,
  fingertips outside, which any nut yaw allows within the wrist's limits, and the nut's centre of mass
  (~1 cm from its centre toward the handle, estimated from the geometry) sits 3.8-4.4 cm from the pinch
  instead of ~6 cm beside it, so the lifted nut hangs tilted only 7-12 degrees.
- Driven on toward the grasp pose, the thumb's pitch (kp 2, at 0.9-1.0 of its 1.22 rad target) gives way,
  the little and ring fingers past the wall keep curling, and the nut slides out downward within ~50 steps;
  the hand is held where the ring stopped it instead (`NutParams.squeeze`, as PickPlaceCan's can), and the
  lift is quick (`NutAssemblyExpert.lift_step`).
- OSC realises only about a quarter of each commanded step per control step far from the target, so the
  carry commands 0.02-0.03 m steps. Re-measuring the in-hand offset every step while carrying makes a
  feedback loop (the nut swings back, the target moves forward, the hand chases it) that flings the nut:
  the offset is measured once after the lift and only low-pass tracked near the peg.
- With the wrist straight the nut's centre sits in front of the grip site (~5 cm) wherever the ring was
  taken, so the wrist straightens (2 degrees a step) on the way to the peg: the grip site then stays within
  reach of the place targets.
- A nut held on while it is pushed down the peg wedges tilted half way; released once its ring is around
  the peg top, it more often slides down on its own. The hole's axis (not the centre of a tilted nut) is
  lined up with the peg.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_index.envs.dex_sim import PALM_DOWN
from lerobot_index.experts.hand_profiles import closing, hand_pose
from lerobot_index.experts.pinch import PinchParams, TopPinchExpert

PEG_TOP_Z = 0.0
"""The round peg's top in the base frame (world 0.95, the base at 0.95)."""


@dataclass
class NutParams(PinchParams):
    grasp_offset: tuple[float, float, float] = (-0.11, 0.0, 0.061)
    move_step: float = 0.025
    """Speed cap (m per step) of the carry's servo command (OSC realises about a quarter of it per step)."""
    ring_radius: float = 0.0425
    """Pinch point's distance from the nut's centre (m): the middle of the ring's wall (radii 3.1-5.4 cm)."""
    carry_clearance: float = 0.05
    """Nut centre above the peg top while it is carried over the peg (m)."""
    lower_step: float = 0.012
    """Speed cap (m per step) while the nut slides down the peg."""
    release_depth: float = 0.02
    """Nut centre below the peg top when the hand opens (m): the ring is around the peg and slides down it
    on its own. Held on, a nut hanging tilted from the hand wedges on the peg half way down."""
    squeeze: float = 0.2
    """Hand joints held this far (rad) past where the ring stopped them, from the lift on: driven on toward
    the grasp pose, the little and ring fingers past the wall keep curling and the nut slides out (module
    docstring)."""
    handle_clearance_deg: float = 60.0
    """Preferred angle about the nut's axis between the pinch point and the handle (degrees): far enough that
    the fingers miss the handle, near enough that the nut's mass (shifted ~1 cm toward the handle) hangs
    closer under the pinch."""

    @classmethod
    def sample(cls, rng: np.random.Generator, hand: str = "fdh6") -> NutParams:
        if hand != "fdh6":
            raise ValueError(f"the NutAssemblyRound expert is tuned for the FDH-6 hand only, not {hand!r}")
        base = PinchParams.sample(rng, hand)
        return cls(
            **{
                **base.to_dict(),
                "grasp_offset": (
                    rng.uniform(-0.113, -0.107),
                    rng.uniform(-0.003, 0.003),
                    rng.uniform(0.058, 0.064),
                ),
                "lift_height": rng.uniform(0.17, 0.2),
            },
            move_step=rng.uniform(0.02, 0.03),
            ring_radius=rng.uniform(0.0415, 0.0435),
            carry_clearance=rng.uniform(0.04, 0.06),
            lower_step=rng.uniform(0.008, 0.014),
            release_depth=rng.uniform(0.015, 0.03),
            handle_clearance_deg=rng.uniform(55.0, 65.0),
            squeeze=rng.uniform(0.15, 0.3),
        )


class NutAssemblyExpert(TopPinchExpert):
    """Pinch the ring, lift, carry the nut's hole over the round peg, lower, release, retreat."""

    params_class = NutParams
    max_wrist_turn = np.radians(70.0)
    """Turn toward the right (fingers toward -y); with waist yaw 0.3 it is reached within 3 degrees at 75."""
    max_wrist_turn_left = np.radians(35.0)
    """Turn toward the midline: the right shoulder roll is at its limit there, 35 degrees is about all."""
    wrist_rate = np.radians(2.0)
    """Wrist turn per step while the nut is carried."""
    lift_step = 0.05
    """Speed cap (m per step) of the lift: the ring slides out of the pinch within ~50 steps of hanging, so
    the lift is quick. A regrasp approaches at the approach's own speed again (`goto`)."""

    phase_order = (
        *TopPinchExpert.phase_order,
        "move",
        "align",
        "lower",
        "release",
        "retreat",
    )
    ends_on_timeout = True
    phase_caps: ClassVar[dict[str, int]] = {
        **TopPinchExpert.phase_caps,
        "pre": 70,
        "descend": 30,
        "lift": 60,
        "move": 120,
        "align": 40,
        "lower": 80,
        "release": 30,
        "retreat": 60,
    }

    table_nut_z = -0.12
    """Nut centre resting on the table (base frame), also around the peg."""
    turn_candidates = 43
    """Wrist turns tried between the limits when choosing where on the ring to pinch (`object_yaw`)."""
    min_handle_clearance_deg = 45.0
    """Least angle (degrees) about the nut's axis between the pinch point and the handle: nearer, the fingers
    land on the handle."""
    handle_penalty = 10.0
    """Cost added to a wrist turn whose pinch point is nearer the handle than that: ruled out in practice."""
    straight_wrist_cost = 0.1
    """Cost per radian of wrist turn: a small preference for straighter wrists."""
    drop_gap = 0.15
    """Grip site's height above the nut centre (m) beyond which the nut counts as dropped."""
    min_axis_vertical = 0.5
    """Vertical component of the nut's axis below which (hanging past 60 degrees) the hole point falls back
    to the nut centre."""
    place_tolerance = 0.015
    """Servo position error (m) at which the carry counts as over the peg."""
    align_tolerance = 0.006
    """Horizontal distance (m) of the hole point from the peg axis at which the lowering begins (the hole
    leaves 1.1 cm of radial clearance)."""
    track_gain = 0.1
    """Low-pass gain with which the in-hand offset follows its measurement near the peg (`over_peg`)."""
    lower_target_clearance = 0.01
    """The lowering aims the nut centre this far (m) above `table_nut_z`."""
    stall_check_steps = 20
    """Control steps into the lowering before it can count as stalled."""
    stall_window = 15
    """Control steps over which a lowering nut that sank less than `stall_drop` counts as stalled (wedged)."""
    stall_drop = 0.003
    """Least sink (m) of a lowering nut over `stall_window` steps: less, it is released where it is."""
    release_fingers = -0.8
    """Finger command (robosuite hand action) of the release pose: open part way."""
    release_steps = 10
    """Control steps over which the hand opens at the release."""
    release_wait_steps = 15
    """Control steps of the release before the retreat."""
    retreat_back = (-0.03, 0.0, 0.03)
    """First target of the retreat (m, base frame, from where it began): back toward the robot, off the
    ring."""
    retreat_back_steps = 15
    """Control steps of that first target."""
    retreat_up = (-0.08, 0.0, 0.12)
    """Second target of the retreat (m, from where it began): back and up."""
    retreat_min_steps = 10
    """Control steps of the retreat before the episode may end (once success has held for
    `hold_after_success` steps)."""

    # ---- geometry -----------------------------------------------------------------------------------------
    def nut_centre(self) -> np.ndarray:
        return self.to_base(self.sim.env.sim.data.xpos[self.sim.object_body_id])

    def peg(self) -> np.ndarray:
        env = self.sim.env
        return self.to_base(env.sim.data.xpos[env.peg2_body_id])

    def handle_dir(self) -> np.ndarray:
        d = self.to_base(self.sim.object_point()) - self.nut_centre()
        d[2] = 0.0
        return d / max(np.linalg.norm(d), 1e-9)

    def object_yaw(self) -> float:
        """The wrist turn for the ring pinch: the pinch point lies straight ahead of the hand, across the
        ring's wall, so the turn picks the point on the ring. Of the turns within the wrist's asymmetric
        limits, the one whose point is `handle_clearance_deg` from the handle (never under
        `min_handle_clearance_deg`), with a small preference for straighter wrists."""
        phi = float(np.arctan2(*self.handle_dir()[1::-1]))
        turns = np.linspace(-self.max_wrist_turn_left, self.max_wrist_turn, self.turn_candidates)
        separation = np.abs((turns - phi + np.pi) % (2 * np.pi) - np.pi)
        miss = np.abs(separation - np.radians(self.p.handle_clearance_deg))
        cost = miss + self.straight_wrist_cost * np.abs(turns)
        cost[separation < np.radians(self.min_handle_clearance_deg)] += self.handle_penalty
        return float(turns[np.argmin(cost)])

    def align_to_object(self) -> None:
        self.grasp_yaw = self.object_yaw()
        self.set_wrist(self.grasp_yaw)

    def object_base(self) -> np.ndarray:
        """The pinch point: on the ring's wall, `ring_radius` from the nut's centre straight ahead of the
        hand (turned by the grasp's wrist turn), at the centre's height."""
        ahead = np.array([np.cos(self.grasp_yaw), np.sin(self.grasp_yaw), 0.0])
        return self.nut_centre() + self.p.ring_radius * ahead

    def set_wrist(self, yaw: float) -> None:
        self.yaw = Rotation.from_euler("z", yaw).as_matrix()
        self.target_rot = self.yaw @ self.tilt @ PALM_DOWN

    def turn_wrist_towards(self, yaw: float) -> None:
        """Turn the wrist target toward `yaw` by at most `wrist_rate` a step (a snap turn shakes the nut)."""
        self.wrist_yaw += float(np.clip(yaw - self.wrist_yaw, -self.wrist_rate, self.wrist_rate))
        self.set_wrist(self.wrist_yaw)

    # ---- phases after the grasp -------------------------------------------------------------------------
    def goto(self, phase: str) -> None:
        super().goto(phase)
        if phase == "pre":  # a regrasp approaches at the approach's speed, whichever phase lost the nut
            self.servo.max_step = self.p.max_step
        elif phase == "lift":
            self.hold_pose = self.hold_where_stopped(self.p.squeeze)
            self.servo.max_step = self.lift_step
        elif phase == "move":
            self.wrist_yaw = self.grasp_yaw
            self.in_hand = self.measured_in_hand()
            self.servo.max_step = self.p.move_step
        elif phase == "lower":
            self.servo.max_step = self.p.lower_step
            self.nut_z_log = []
        elif phase == "release":
            self.release_at = self.sim.eef_pose_base()[0]
        elif phase == "retreat":
            self.retreat_from = self.sim.eef_pose_base()[0]
            self.servo.max_step = self.p.max_step

    def dropped(self) -> bool:
        """The nut fell out of the hand on the way: it lies far below the hand (the hand goes back for it)."""
        gap = self.sim.eef_pose_base()[0][2] - self.nut_centre()[2]
        return gap > self.drop_gap and self.retries < self.max_retries

    @property
    def release_pose(self) -> np.ndarray:
        return hand_pose(self.release_fingers, self.p.grasp_thumb)

    def hole_point(self) -> np.ndarray:
        """Where the hole's axis crosses the height of the peg top: the point to put on the peg axis.

        A lifted nut hangs tilted (7-12 degrees from the ring pinch); lined up by its centre it meets the peg
        top off-centre and wedges, lined up by its axis it slides on."""
        centre = self.nut_centre()
        axis = self.object_rotation_base()[:, 2]
        if abs(axis[2]) < self.min_axis_vertical:  # hanging past 60 degrees: no sensible axis point
            return centre
        return centre + (PEG_TOP_Z - centre[2]) / axis[2] * axis

    def measured_in_hand(self) -> np.ndarray:
        """Grip site minus the hole point (x, y) and minus the nut centre (z), in the frame of the wrist's
        turn (it turns with the wrist)."""
        eef = self.sim.eef_pose_base()[0]
        rel = eef - self.hole_point()
        rel[2] = eef[2] - self.nut_centre()[2]
        return self.yaw.T @ rel

    def over_peg(self, height: float, track: float = 0.0) -> np.ndarray:
        """Grip-site target that puts the hole point on the peg axis and the nut centre at `height`.

        The in-hand offset is the one measured after the lift, turned with the wrist. While the hand moves
        fast it is not re-measured: a nut swinging back in the hand would push the target forward, and the
        hand after it (a feedback loop that flings the nut). Near the peg (`track` > 0) it follows the
        measured offset through a low-pass filter, which corrects slips without that loop."""
        if track > 0.0:
            self.in_hand += track * (self.measured_in_hand() - self.in_hand)
        rel = self.yaw @ self.in_hand
        peg = self.peg()
        return np.array([peg[0] + rel[0], peg[1] + rel[1], height + rel[2]])

    def after_grasp(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, phase = self.p, self.phase
        if phase == "lift":
            return self.lift_to(g + np.array([0.0, 0.0, p.lift_height]), self.hold_pose)
        if phase in ("move", "align", "lower") and self.dropped():
            self.set_wrist(0.0)
            return self.regrasp()
        carry = PEG_TOP_Z + p.carry_clearance
        if phase in ("move", "align"):
            # the wrist straightens on the way: held straight, the nut's centre sits in front of the grip
            # site wherever the ring was taken, so the grip site stays within reach
            self.turn_wrist_towards(0.0)
            nut, peg = self.hole_point(), self.peg()
            off = float(np.linalg.norm(nut[:2] - peg[:2]))
            started = self.t_phase > self.min_phase_steps
            if phase == "move" and self._dist < self.place_tolerance and started and self.wrist_yaw == 0.0:
                self.goto("align")
            elif phase == "align" and off < self.align_tolerance and started:
                self.goto("lower")
            return self.over_peg(carry, track=self.track_gain if phase == "align" else 0.0), self.hold_pose
        if phase == "lower":
            target = self.over_peg(self.table_nut_z + self.lower_target_clearance, track=self.track_gain)
            nut_z = self.nut_centre()[2]
            self.nut_z_log.append(nut_z)
            stalled = (
                self.t_phase > self.stall_check_steps
                and self.nut_z_log[-self.stall_window] - nut_z < self.stall_drop
            )
            if (nut_z < PEG_TOP_Z - p.release_depth or stalled) and self.t_phase > self.min_phase_steps:
                self.goto("release")
            return target, self.hold_pose
        if phase == "release":
            hand = closing(self.hold_pose, self.release_pose, self.t_phase / self.release_steps, "linear")
            if self.t_phase >= self.release_wait_steps:
                self.goto("retreat")
            return self.release_at, hand
        # retreat: back toward the robot and up, off the ring
        first = self.t_phase < self.retreat_back_steps
        back = np.array(self.retreat_back) if first else np.array(self.retreat_up)
        held_off = self.first_success is not None and self.steps - self.first_success >= p.hold_after_success
        if held_off and self.t_phase >= self.retreat_min_steps:
            self.done = True
        return self.retreat_from + back, self.release_pose
