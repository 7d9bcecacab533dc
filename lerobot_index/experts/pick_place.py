"""Scripted PickPlaceCan expert (GR-1 + dexterous hand): the can from bin1 into its bin2 quadrant.

Phases: pre (above the can, hand pre-shaped) -> descend -> close -> settle -> lift (above the bin walls) ->
move (over the can's bin2 compartment, turning the wrist on the way) -> lower -> release -> retreat.
The grasp is the Lift/Stack top pinch (`TopPinchExpert`: palm down, fingers forward, thumb under the palm)
with the fingers pitched down; every episode samples its own style (`PickPlaceParams.sample`): approach
offsets and speed, tilt, pitch, pre-shape, grasp pose, closing delay/duration/profile, squeeze, carry
speed and height, place point, wrist turn, release.

Facts it relies on (robosuite 1.5.2, 30 Hz, torso yaw 0.6 / pitch 0.85 as for Lift); the measurements
behind them: `benchmarks/experts_history.md`.
- Scene, base frame (`robot0_base` at world (-0.30, -0.10, 0.95) for the bins arena): the can (radius
  0.025, top 0.04 above and bottom 0.06 below its centre, ~0.02 kg) rests with its centre at z -0.09 in
  bin1, x 0.28..0.52, y -0.32..0.02. Its target is the +x/+y compartment of bin2: walls at x 0.40 / 0.60
  and y 0.38 / 0.63; all walls top out at z -0.05. Success = the can's centre inside that quadrant, below
  z -0.05, the grip site > 4.2 cm from it. Between the bins stand bin1's +y wall (y 0.10) and bin2's -y
  wall (y 0.13); bin1's far wall is at x 0.59.
- Reach: palm down with the fingers level, the near row of bin1 (x 0.28) is out of reach (the wrist at its
  limits); pitching the fingers down by 20-40 degrees about the base y axis brings every can position within
  1 cm. bin2's compartment is out of reach for the grip site itself (the right shoulder roll sits at its
  limit toward the midline), but the can hangs ~12 cm ahead of the grip site along the fingers: turning the
  wrist 45-90 degrees toward +y (fingers level) carries the can's centre into the compartment. With the
  fingers pitched down the can cannot be set down low in the compartment, so it is dropped from ~6 cm: the
  compartment's walls keep it in.
- Grasp: the cube's pinch (grip site 8 cm above the can's centre) holds the can by its top rim and lets it
  slide out; ~3 cm above the centre, 12 cm behind, the pinch closes across the can's upper half, the can
  tilting 20-40 degrees in the hand, and the lower the pinch, the nearer the can's middle it closes and the
  less the can tips out of the hand in the carry. Driving the fingers on toward the grasp pose keeps them
  curling and rolls the can out; the hand holds them where the can stopped them plus a 0.25-0.35 rad squeeze,
  firm enough that the hold's commanded aperture, and γ with it, reads closed rather than half-open (as the
  closing and the release do). The descent stalls 1-3 cm above its grasp point (fingertips on the can);
  the hand closes once it is within 3 cm.
- Waits end on what a policy observes (hand and can poses, the hand's last three joint vectors) rather than
  on a clock: a policy cannot tell one step of a stalled descent that waits for its step cap from the next,
  and one imitating it waits a random time, pressing on the can. So the descent and the
  lowering end on a distance, and the settle before the lift (two still control steps) and the hold after
  the release (two steps) are short enough for the hand's joint history to show. The step caps stay as a
  fallback; the closing's 0-5 step delay is the one other clock.
- Carry: OSC realises only part of each delta, so a far-off carry target trails and sags, and the tilted can
  catches the walls between the bins: hence a set-point 4-6 cm ahead of the hand at the carry height, a
  stiffer servo integrating from 8 cm out, and the can pulled in to x <= 0.45 before the carry. The
  set-point is a function of what a policy observes (hand, can), not of time: a set-point gliding on its own
  clock from the hand starts each carry with near-zero commands that a policy cannot tell from a stop.
  With the can's bottom 9-12 cm above the walls the arm stalls at the start of carries from bin1's far half;
  it is carried 5-7 cm above them.
- Release: the opened fingers may not uncurl past the can, which stays hooked in them and would rise with a
  straight-up retreat; backing off 12 cm horizontally against the fingers first lets the compartment's near
  wall strip it off.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from lerobot_index.envs.dex_sim import PALM_DOWN, DexSim
from lerobot_index.experts.hand_profiles import PROFILES, closing, hand_pose
from lerobot_index.experts.pinch import PinchParams, TopPinchExpert

WALL_TOP_Z = -0.05
"""Top of both bins' walls and dividers in the base frame (m)."""
MAX_CARRY_X = 0.45
"""Farthest the can's centre is carried (base x, m); bin1's far wall stands at x 0.59."""
STRIP_DISTANCE = 0.12
"""How far the hand backs off horizontally after the release, before rising (m)."""
STRIP_STEPS = 20
"""Control steps of that back-off."""
CAN_BOTTOM = 0.06
"""Can centre above its bottom (m)."""


def rot(axis: str, degrees: float) -> np.ndarray:
    return Rotation.from_euler(axis, degrees, degrees=True).as_matrix()


@dataclass
class PickPlaceParams(PinchParams):
    """PinchParams plus the carry and the place. Positions in the base frame."""

    grasp_offset: tuple[float, float, float] = (-0.12, 0.0, 0.028)
    squeeze: float = 0.15
    """Hand joints held this far (rad) past where the can stopped them, from the lift on."""
    hand_pitch_deg: float = 25.0
    """Fingers pitched down about the base y axis: what makes bin1's near row reachable."""
    travel_gain: float = 2.5
    """Servo gain while carrying and retreating."""
    carry_lookahead: float = 0.05
    """How far ahead of the hand (m, horizontal) the carry's set-point runs: it sets the carry speed."""
    carry_clearance: float = 0.06
    """Can bottom above the wall tops while carried (m); much higher, the arm stalls (module docstring)."""
    place_xy: tuple[float, float] = (0.485, 0.485)
    """Where the can's centre is put down in bin2's compartment (base x, y)."""
    place_yaw_deg: float = 65.0
    """Wrist turn toward +y at the place (about the base z axis)."""
    place_pitch_deg: float = 0.0
    """Finger pitch at the place: pitched fingers cannot reach down into bin2's compartment."""
    drop_height: float = 0.06
    """Can centre above its resting height when released (m): the compartment's walls keep it in."""
    release_fingers: float = -0.8
    release_steps: int = 12
    retreat_height: float = 0.1

    @classmethod
    def sample(cls, rng: np.random.Generator, hand: str = "fdh6") -> PickPlaceParams:
        if hand != "fdh6":
            raise ValueError(f"the PickPlaceCan expert is tuned for the FDH-6 hand only, not {hand!r}")
        return cls(
            grasp_offset=(rng.uniform(-0.123, -0.117), rng.uniform(-0.003, 0.003), rng.uniform(0.025, 0.032)),
            squeeze=rng.uniform(0.25, 0.35),
            pre_height=rng.uniform(0.05, 0.07),
            approach_detour=(rng.uniform(-0.015, 0.005), rng.uniform(-0.015, 0.015)),
            max_step=rng.uniform(0.022, 0.035),
            tilt_deg=rng.uniform(-11.0, -6.0),
            pre_fingers=rng.uniform(-1.0, -0.8),
            pre_thumb=rng.uniform(0.9, 1.0),
            grasp_fingers=rng.uniform(0.6, 0.75),
            grasp_thumb=rng.uniform(0.95, 1.0),
            close_delay=int(rng.integers(0, 6)),
            close_steps=int(rng.integers(12, 30)),
            profile=str(rng.choice(sorted(PROFILES))),
            settle_steps=2,
            hand_pitch_deg=rng.uniform(20.0, 30.0),
            travel_gain=rng.uniform(2.0, 3.0),
            carry_lookahead=rng.uniform(0.04, 0.06),
            carry_clearance=rng.uniform(0.05, 0.07),
            place_xy=(rng.uniform(0.47, 0.50), rng.uniform(0.47, 0.50)),
            place_yaw_deg=rng.uniform(55.0, 75.0),
            place_pitch_deg=rng.uniform(-5.0, 5.0),
            drop_height=rng.uniform(0.05, 0.07),
            release_fingers=rng.uniform(-0.9, -0.6),
            release_steps=int(rng.integers(8, 16)),
            retreat_height=rng.uniform(0.08, 0.12),
        )


class PickPlaceCanExpert(TopPinchExpert):
    """Top-pinch the can in bin1, carry it over the walls, set it down in its bin2 compartment, let go."""

    params_class = PickPlaceParams
    align_yaw = False  # a can looks the same at every yaw
    phase_order = (*TopPinchExpert.phase_order, "move", "lower", "release", "retreat")
    ends_on_timeout = True
    phase_caps: ClassVar[dict[str, int]] = {
        **TopPinchExpert.phase_caps,
        "lift": 60,
        "move": 200,
        "lower": 45,
        "descend": 30,
        "release": 40,
        "retreat": 60,
    }
    grasp_kp = 1.0
    """Servo gain outside free-space travel (the servo's default)."""
    grasp_integral_zone = 0.03
    """Servo integral zone (m) outside free-space travel (the servo's default)."""
    travel_max_step = 0.05
    """Servo step cap (m per control step) in free-space travel: the carry and the retreat."""
    travel_integral_zone = 0.08
    """Servo integral zone (m) in free-space travel: integrating from farther out keeps the carried can from
    sagging below its path, under the wall tops."""
    turn_distance = 0.35
    """Distance from the goal (m, horizontal) at which the wrist starts turning toward the place."""
    turn_path_fraction = 0.8
    """Fraction of `turn_distance`, counted from where the turn starts, by which the wrist has turned to the
    place orientation."""
    grasp_tolerance = 0.03
    """Servo position error (m) at which the descent counts as at the grasp point and the hand closes. The
    fingertips meet the can 1-3 cm above the grasp point and the descent stalls there: a tighter tolerance
    would close on the phase's step cap, a clock a policy cannot observe."""
    place_tolerance = 0.015
    """Servo position error (m) at which the carry counts as arrived."""
    lower_tolerance = 0.03
    """Servo position error (m) at which the lowering counts as arrived and the hand opens: the arm stalls
    short of the release point in bin2's compartment, and the phase's step cap is a clock a policy cannot
    observe."""
    release_hold_steps = 2
    """Control steps the hand stays put after the fingers have opened, before the retreat."""
    retreat_settle_steps = 10
    """Control steps after the strip-off, at the retreat's height, before the episode may end."""

    def __init__(self, sim: DexSim, params: PickPlaceParams):
        super().__init__(sim, params)
        self.rest_z = self.object_base()[2]

    # ---- orientation: fingers pitched down for the pick, wrist turned toward +y for the place --------------
    def align_to_object(self) -> None:
        self.yaw = rot("y", self.p.hand_pitch_deg)  # the grasp frame; `grasp_target` turns the offset with it
        self.pick_rot = self.yaw @ self.tilt @ PALM_DOWN
        turn = rot("z", self.p.place_yaw_deg) @ rot("y", self.p.place_pitch_deg)
        self.place_rot = turn @ self.tilt @ PALM_DOWN
        self.turn = Slerp([0.0, 1.0], Rotation.from_matrix([self.pick_rot, self.place_rot]))
        self.target_rot = self.pick_rot

    def goto(self, phase: str) -> None:
        super().goto(phase)
        # Free-space travel gets a stiffer, faster servo: OSC realises only part of each delta, so at kp 1
        # the hand trails its set-point by ~6x the step, too slow for the task's horizon.
        fast = phase in ("move", "retreat")
        self.servo.kp = self.p.travel_gain if fast else self.grasp_kp
        self.servo.max_step = self.travel_max_step if fast else self.p.max_step
        # and integrates from farther out, or the carried can sags ~3 cm below the path (under the wall tops)
        self.servo.integral_zone = self.travel_integral_zone if fast else self.grasp_integral_zone
        if phase == "lift":
            # Hold the fingers where the can stopped them, plus a squeeze: left driving toward the grasp pose,
            # the low-gain fingers keep curling and roll the round can out of the pinch
            self.hold_pose = self.hold_where_stopped(self.p.squeeze)
        if phase == "move":  # the can's actual place in the hand (hand frame), not the nominal one
            pos, r = self.sim.eef_pose_base()
            self.can_in_hand = r.T @ (self.object_base() - pos)
        elif phase == "retreat":
            self.retreat_from = self.sim.eef_pose_base()[0]
            along_fingers = self.place_rot @ self.can_in_hand * np.array([1.0, 1.0, 0.0])
            self.strip = -STRIP_DISTANCE * along_fingers / np.linalg.norm(along_fingers)

    def grip_for(self, can: np.ndarray, hand_rot: np.ndarray) -> np.ndarray:
        """Grip-site target that puts the held can's centre at `can` with the hand at `hand_rot`."""
        return can - hand_rot @ self.can_in_hand

    @property
    def carry_z(self) -> float:
        return WALL_TOP_Z + CAN_BOTTOM + self.p.carry_clearance

    def after_grasp(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, phase = self.p, self.phase
        if phase == "lift":
            # up until the can's bottom clears the walls, pulled in from bin1's far wall: the carried can
            # tilts and swings out along the fingers as the wrist turns, and would catch the far wall
            pull_in = min(0.0, MAX_CARRY_X - self.anchor[0])
            return self.lift_to(g + np.array([pull_in, 0.0, self.carry_z - self.anchor[2]]), self.hold_pose)
        above = np.array([*p.place_xy, self.carry_z])
        if phase == "move":
            # A set-point a fixed lookahead ahead of the hand, at the carry height, toward the goal: a far
            # target makes OSC lag and sag by centimetres (the can hits bin1's wall), and the command stays a
            # function of what a policy observes. The wrist turns with the distance left, finishing a little
            # before the goal.
            pos = self.sim.eef_pose_base()[0]
            goal = self.grip_for(above, self.place_rot)
            left = goal[:2] - pos[:2]
            distance = float(np.linalg.norm(left))
            step = left * min(1.0, p.carry_lookahead / (distance + 1e-9))
            target = np.array([*(pos[:2] + step), goal[2]])
            frac = np.clip((1.0 - distance / self.turn_distance) / self.turn_path_fraction, 0.0, 1.0)
            self.target_rot = self.turn(frac).as_matrix()
            if distance < p.carry_lookahead and self._dist is not None and self._dist < self.place_tolerance:
                self.goto("lower")
            return target, self.hold_pose
        self.target_rot = self.place_rot
        release_at = np.array([*p.place_xy, self.rest_z + p.drop_height])
        down = self.grip_for(release_at, self.place_rot)
        if phase == "lower":
            if (
                self._dist is not None
                and self._dist < self.lower_tolerance
                and self.t_phase > self.min_phase_steps
            ):
                self.goto("release")
            return down, self.hold_pose
        release = hand_pose(p.release_fingers, p.grasp_thumb)
        if phase == "release":
            hand = closing(self.hold_pose, release, self.t_phase / p.release_steps, "linear")
            if self.t_phase >= p.release_steps + self.release_hold_steps:
                self.goto("retreat")
            return down, hand
        # retreat: back against the fingers' direction first, so the compartment's wall strips off a can still
        # hooked in the curled fingers (they cannot uncurl past it), then up, clear of the can and the walls
        stripping = self.t_phase < STRIP_STEPS
        target = self.retreat_from + self.strip + np.array([0.0, 0.0, 0.0 if stripping else p.retreat_height])
        if not stripping and self._dist is not None and self._dist < self.arrive_tolerance:
            self.done = self.done or self.t_phase > STRIP_STEPS + self.retreat_settle_steps
        return target, release
