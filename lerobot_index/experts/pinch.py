"""Scripted top-pinch experts (GR-1 + dexterous hand), driving the env through its 12-D physical action.

Palm down (`PALM_DOWN` tilted a few degrees, turned up to 20 degrees with the cube's yaw), fingers forward,
thumb under the palm. Phases: pre (above the grasp point, hand pre-shaped) -> descend -> close (pre-shape ->
grasp pose along a sampled profile) -> lift, and for Stack: move over cubeB -> lower -> release -> retreat.
A grasp that slips on the lift is retried from above the object, up to twice; Stack also goes back for a cube
dropped in the carry (a regrasp) and, once, for one that fell off cubeB after the release. Every episode
samples its own approach offsets, speed, tilt, pre-shape, grasp pose and closing timing
(`PinchParams.sample`), so the demonstrations vary like a person's would, and the hand's closing timing is
what γ measures. Background: `shared/notes/gr1-scripted-expert.md` (written for 20 Hz control; the values
here are for 30 Hz). The measurements behind the choices: `benchmarks/experts_history.md`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_index.envs.dex_sim import PALM_DOWN, DexSim
from lerobot_index.experts.hand_profiles import PROFILES, closing, hand_pose
from lerobot_index.experts.servo import PoseServo


@dataclass(frozen=True)
class HandGrasp:
    """Ranges (sampled uniformly per episode) of what differs between hands in the top pinch."""

    x: tuple[float, float]
    """Grip site behind the object's centre along the approach (m, base frame)."""
    z: tuple[float, float]
    """Grip site above the object's centre (m)."""
    fingers: tuple[float, float]
    """Finger closure of the grasp pose (robosuite hand action)."""


HAND_GRASPS = {
    # grip site ~11 cm behind and ~6 cm above the cube's centre; from ~12.5 cm behind the pinch tips the cube
    "fdh6": HandGrasp(x=(-0.113, -0.107), z=(0.057, 0.063), fingers=(0.6, 0.75)),
    # the Inspire's shorter fingers pinch lower and need less closure than the FDH-6's
    "inspire": HandGrasp(x=(-0.106, -0.099), z=(0.033, 0.040), fingers=(0.3, 0.45)),
}


@dataclass
class PinchParams:
    """One episode's style. Offsets are in the base frame, relative to the task object's reach point."""

    grasp_offset: tuple[float, float, float] = (-0.11, 0.0, 0.06)
    pre_height: float = 0.06
    approach_detour: tuple[float, float] = (0.0, 0.0)
    """Lateral offset (x, y) of the pre-grasp point: the approach path differs, the grasp does not."""
    max_step: float = 0.03
    tilt_deg: float = -8.5
    """Rotation of the palm-down orientation about the base x axis."""
    pre_fingers: float = -1.0
    pre_thumb: float = 0.5
    grasp_fingers: float = 0.1
    grasp_thumb: float = 0.5
    close_delay: int = 0
    """Control steps between reaching the grasp point and starting to close."""
    close_steps: int = 20
    profile: str = "linear"
    settle_steps: int = 8
    """Steps holding the grasp before lifting, counted once the fingers have stopped closing."""
    lift_height: float = 0.15
    hold_after_success: int = 6
    # Stack only
    place_height: float = 0.04
    """cubeA centre above cubeB centre when released (contact at 0.045: a slight press)."""

    @classmethod
    def sample(cls, rng: np.random.Generator, hand: str = "fdh6") -> PinchParams:
        grasp = HAND_GRASPS[hand]
        return cls(
            grasp_offset=(rng.uniform(*grasp.x), rng.uniform(-0.003, 0.003), rng.uniform(*grasp.z)),
            pre_height=rng.uniform(0.05, 0.07),
            approach_detour=(rng.uniform(-0.015, 0.005), rng.uniform(-0.015, 0.015)),
            max_step=rng.uniform(0.022, 0.035),
            tilt_deg=rng.uniform(-11.0, -6.0),
            pre_fingers=rng.uniform(-1.0, -0.8),
            pre_thumb=rng.uniform(0.9, 1.0),
            grasp_fingers=rng.uniform(*grasp.fingers),
            grasp_thumb=rng.uniform(0.95, 1.0),
            close_delay=int(rng.integers(0, 6)),
            close_steps=int(rng.integers(12, 30)),
            profile=str(rng.choice(sorted(PROFILES))),
            settle_steps=int(rng.integers(6, 12)),
            lift_height=rng.uniform(0.12, 0.17),
            hold_after_success=int(rng.integers(4, 9)),
        )

    def to_dict(self) -> dict:
        return asdict(self)


class TopPinchExpert:
    """Lift: pre -> descend -> close -> lift. Subclasses append phases after the lift."""

    params_class: ClassVar[type[PinchParams]] = PinchParams
    """The style type `run_expert_episode` samples for this expert."""
    align_yaw = True
    """Turn the wrist with the object's yaw (cubes); False for round objects."""
    max_wrist_turn = np.radians(20.0)
    """Wider turns swing the grasp point sideways toward the edge of the arm's workspace."""

    min_phase_steps = 3
    """Control steps a phase runs before the servo error may end it: at first that error still measures the
    previous phase's target."""
    arrive_tolerance = 0.02
    """Servo position error (m) at which the hand counts as at its target: the pre-grasp point, the top of
    the lift."""
    grasp_tolerance = 0.01
    """Servo position error (m) at which the descent counts as at the grasp point, and the hand closes."""
    shape_tolerance = 0.3
    """Largest joint error (rad) of a hand that counts as shaped (`hand_shaped`): the low-gain thumb bend
    settles ~0.23 rad short of its command under gravity."""
    still_speed = 0.01
    """Fastest hand joint motion (rad per control step) at which the closing fingers count as stopped."""
    slip_check_steps = 12
    """Control steps into the lift after which an object still at its grasp height counts as slipped."""
    min_lift = 0.01
    """Rise (m) of the object above where it was grasped that counts as lifted with the hand."""

    phase_order: ClassVar[tuple[str, ...]] = ("pre", "descend", "close_wait", "settle", "lift")
    ends_on_timeout = False
    """Lift keeps holding the object up to the horizon; Stack is over once its retreat overruns."""
    phase_caps: ClassVar[dict[str, int]] = {
        "pre": 150,
        "descend": 60,
        "close_wait": 60,
        "settle": 60,
        "lift": 90,
    }

    def __init__(self, sim: DexSim, params: PinchParams):
        self.sim = sim
        self.p = params
        self.servo = PoseServo(max_step=params.max_step)
        self.tilt = Rotation.from_euler("x", params.tilt_deg, degrees=True).as_matrix()
        self.align_to_object()
        self.pre_shape = hand_pose(params.pre_fingers, params.pre_thumb)
        self.grasp_pose = hand_pose(params.grasp_fingers, params.grasp_thumb)
        self.phase = "pre"
        self.t_phase = 0
        self.steps = 0
        self.first_success: int | None = None
        self.retries = 0
        self.max_retries = 2
        self.anchor = self.object_base()
        self._dist: float | None = None
        """Position error of the last servo command (m); phases advance on it."""
        self.done = False
        self._last_hand_q: np.ndarray | None = None
        self.still_steps = 0

    # ---- geometry in the base frame -----------------------------------------------------------------
    def to_base(self, world: np.ndarray) -> np.ndarray:
        t, r = self.sim.base_pose()
        return r.T @ (world - t)

    def object_base(self) -> np.ndarray:
        return self.to_base(self.sim.object_point())

    def object_rotation_base(self) -> np.ndarray:
        """The task object's orientation (3x3) in the base frame."""
        _, r = self.sim.base_pose()
        return r.T @ self.sim.env.sim.data.xmat[self.sim.object_body_id].reshape(3, 3)

    def object_yaw(self) -> float:
        """The object's yaw about the base z axis, folded into [-45, 45) degrees (a cube looks the same every
        quarter turn): the wrist turns at most 45 degrees to put the pinch across two faces."""
        rot = self.object_rotation_base()
        yaw = np.arctan2(rot[1, 0], rot[0, 0])
        return float((yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4)

    def align_to_object(self) -> None:
        """Palm-down orientation and grasp offset turned with the object's yaw."""
        yaw = np.clip(self.object_yaw(), -self.max_wrist_turn, self.max_wrist_turn) if self.align_yaw else 0.0
        self.yaw = Rotation.from_euler("z", yaw).as_matrix()
        self.target_rot = self.yaw @ self.tilt @ PALM_DOWN

    def grasp_target(self) -> np.ndarray:
        return self.anchor + self.yaw @ np.asarray(self.p.grasp_offset)

    def hand_shaped(self, pose: np.ndarray, tolerance: float | None = None) -> bool:
        """The hand's joints are within `tolerance` (rad; default `shape_tolerance`) of `pose`.

        Descending before the thumb has turned and bent under the palm drives its tip onto the object's top,
        and the descent stalls there."""
        tolerance = self.shape_tolerance if tolerance is None else tolerance
        error = self.sim.hand_qpos() - self.sim.hand.normalized_to_joints(pose)
        return bool(np.abs(error).max() < tolerance)

    def hold_where_stopped(self, squeeze: float) -> np.ndarray:
        """Hand action that holds the joints where the object stopped them, plus `squeeze` (rad).

        Left driving toward the grasp pose, the low-gain fingers keep curling and roll a round object out of
        the pinch (PickPlaceCan's can, NutAssemblyRound's ring)."""
        q = self.sim.hand_qpos() + squeeze
        return np.clip(self.sim.hand.joints_to_normalized(q), -1.0, 1.0)

    def hand_speed(self) -> float:
        """Fastest hand joint's motion since the previous control step (rad per step)."""
        q = self.sim.hand_qpos()
        previous, self._last_hand_q = self._last_hand_q, q
        return float(np.abs(q - previous).max()) if previous is not None else np.inf

    # ---- phase machine ------------------------------------------------------------------------------
    def goto(self, phase: str) -> None:
        self.phase, self.t_phase = phase, 0
        self.still_steps = 0
        self.servo.reset_integral()

    def plan(self) -> tuple[np.ndarray, np.ndarray]:
        """(target position, hand action) of the current phase; advances phases on the last step's error."""
        p, phase, dist = self.p, self.phase, self._dist
        if phase == "pre":
            self.anchor = self.object_base()  # follow the object until the descent; then never chase it
            g = self.grasp_target()
            target = g + np.array([*p.approach_detour, p.pre_height])
            arrived = (
                dist is not None and dist < self.arrive_tolerance and self.t_phase > self.min_phase_steps
            )
            if arrived and self.hand_shaped(self.pre_shape):
                self.goto("descend")
            return target, self.pre_shape
        g = self.grasp_target()
        if phase == "descend":
            if dist is not None and dist < self.grasp_tolerance and self.t_phase > self.min_phase_steps:
                self.goto("close_wait")
            return g, self.pre_shape
        if phase == "close_wait":
            progress = (self.t_phase - p.close_delay) / p.close_steps
            if progress >= 1.0:
                self.goto("settle")
            return g, closing(self.pre_shape, self.grasp_pose, progress, p.profile)
        if phase == "settle":
            # Lifting while the fingers still close lets them push the object against the thumb and out of
            # the hand: the settle is counted from when they have stopped.
            if self.hand_speed() > self.still_speed:
                self.still_steps = 0
            self.still_steps += 1
            if self.still_steps >= p.settle_steps:
                self.goto("lift")
            return g, self.grasp_pose
        return self.after_grasp(g)

    def after_grasp(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.first_success is not None and self.steps - self.first_success >= self.p.hold_after_success:
            self.done = True
        if self.lost_grasp():
            return self.regrasp()
        return g + np.array([0.0, 0.0, self.p.lift_height]), self.grasp_pose

    def lift_to(self, target: np.ndarray, hand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The lift of an expert that carries the object on: a lost grasp is retried from above; once the hand
        is up at `target`, the "move" phase follows."""
        if self.lost_grasp():
            return self.regrasp()
        if (
            self._dist is not None
            and self._dist < self.arrive_tolerance
            and self.t_phase > self.min_phase_steps
        ):
            self.goto("move")
        return target, hand

    def lost_grasp(self) -> bool:
        """The hand is well on its way up but the object stayed behind: it slipped, or was never held."""
        lifted = self.object_base()[2] - self.anchor[2]
        return (
            self.t_phase > self.slip_check_steps
            and lifted < self.min_lift
            and self.retries < self.max_retries
        )

    def regrasp(self) -> tuple[np.ndarray, np.ndarray]:
        """Open and go around again from above the object's new place, as a person would."""
        self.retries += 1
        return self.go_around()

    def go_around(self) -> tuple[np.ndarray, np.ndarray]:
        """Start over above the object's new place, hand pre-shaped: the first target of the "pre" phase."""
        self.goto("pre")
        self.anchor = self.object_base()
        self.align_to_object()
        return self.grasp_target() + np.array([0.0, 0.0, self.p.pre_height]), self.pre_shape

    def act(self) -> np.ndarray:
        """The 12-D physical action for this control step."""
        pos, rot = self.sim.eef_pose_base()
        target, hand = self.plan()
        if self.t_phase > self.phase_caps.get(self.phase, 10_000):
            self._advance_on_timeout()
        eef, self._dist = self.servo.command(pos, rot, target, self.target_rot)
        self.t_phase += 1
        self.steps += 1
        return np.concatenate([eef, self.sim.hand.normalized_to_joints(hand)])

    def _advance_on_timeout(self) -> None:
        """A phase that overran its cap moves on to the next one; the last one ends the episode."""
        order = self.phase_order
        if self.phase == order[-1]:
            self.done = self.done or self.ends_on_timeout
        elif self.phase in order:
            self.goto(order[order.index(self.phase) + 1])

    def observe(self, success: bool) -> None:
        """Tell the expert the task's success after the step it commanded."""
        if success and self.first_success is None:
            self.first_success = self.steps


def level_rotation(object_rot: np.ndarray, max_angle: float) -> np.ndarray:
    """The rotation (base frame) that turns a cube's most nearly vertical axis onto +z, by at most `max_angle`
    (rad). `object_rot` is the cube's orientation in the base frame."""
    column = int(np.argmax(np.abs(object_rot[2])))
    up = object_rot[:, column] * np.sign(object_rot[2, column])
    axis = np.cross(up, [0.0, 0.0, 1.0])
    sine = float(np.linalg.norm(axis))
    if sine < 1e-9:
        return np.eye(3)
    angle = min(float(np.arctan2(sine, up[2])), max_angle)
    return Rotation.from_rotvec(axis / sine * angle).as_matrix()


class StackExpert(TopPinchExpert):
    """Lift cubeA, carry it over cubeB, lower, release, retreat; done once the stack stands on its own.

    - Carry: the pinch holds cubeA pitched, and a cube set down pitched lands on one edge; the hand turns to
      hang it level (`level_held_cube`), so that it is set down flat and centred on cubeB.
    - Release: the fingers open part way (`release_pose`) while the hand backs off (`release_backoff`): the
      thumb, its rotation at its joint limit, presses cubeA's near face forward, and once the fingers no
      longer hold the cube against it, it would slide the cube onto cubeB's far edge and tip it off.
    - Retreat: back first, pulling the thumb off cubeA's near face, then back and up.
    - Recovery, as a person would: a cube dropped in the carry or the lowering (`dropped`) is picked up again
      (a regrasp, up to `max_retries` in all), and one that fell off cubeB in the release or the retreat is
      picked up and stacked again once (`max_restacks`). Stack's horizon leaves time for these second tries.
    """

    phase_order = (*TopPinchExpert.phase_order, "move", "lower", "release", "retreat")
    ends_on_timeout = True
    phase_caps: ClassVar[dict[str, int]] = {
        **TopPinchExpert.phase_caps,
        "lift": 60,
        "move": 120,
        "lower": 60,
        "release": 40,
        "retreat": 60,
    }
    max_level_turn = np.radians(35.0)
    """Largest turn of the hand that levels the held cube (the pinch holds it pitched by up to ~37
    degrees)."""
    release_steps = 12
    """Control steps over which the fingers open at the release."""
    release_backoff = 0.006
    """How far (m) the hand backs off while it opens at the release, relieving the thumb's push."""
    max_restacks = 1
    """Times the hand goes back for a cube that fell off cubeB after the release (separate from the regrasps
    of a cube that slipped in the lift or was dropped in the carry)."""
    carry_height = 0.09
    """cubeA's centre above cubeB's centre while it is carried over cubeB (m): 4.5 cm above contact."""
    place_tolerance = 0.015
    """Servo position error (m) at which the hand counts as over cubeB, and the lowering begins."""
    lower_tolerance = 0.008
    """Servo position error (m) at which cubeA counts as set down on cubeB, and the hand opens."""
    drop_margin = 0.005
    """How far (m) cubeA's centre must be below cubeB's top to count as dropped."""
    release_fingers = -0.8
    """Finger command (robosuite hand action) of the release pose: open only part way, as straight fingers
    would sweep forward and push cubeA off cubeB."""
    release_open_tolerance = 0.35
    """Largest joint error (rad) of a hand that counts as opened at the release: still curled, any retreat
    drags cubeA along."""
    retreat_back = (-0.05, 0.0, 0.015)
    """First target of the retreat (m, base frame, from where the hand opened): back, off cubeA's near
    face."""
    retreat_back_steps = 15
    """Control steps of that first target."""
    retreat_up = (-0.07, 0.0, 0.12)
    """Second target of the retreat (m, from where the hand opened): back and up, clear of the stack."""
    retreat_steps = 40
    """Control steps into the retreat at which the stack is checked: standing, the episode ends; fallen,
    the hand goes back for cubeA (`max_restacks`)."""

    def __init__(self, sim: DexSim, params: PinchParams):
        super().__init__(sim, params)
        self.restacks = 0

    def goto(self, phase: str) -> None:
        super().goto(phase)
        if phase == "move":  # the cube's actual place in the hand, not the nominal one
            self.in_hand = self.sim.eef_pose_base()[0] - self.object_base()
        elif phase == "retreat":
            self.retreat_from = self.sim.eef_pose_base()[0]

    @property
    def release_pose(self) -> np.ndarray:
        return hand_pose(self.release_fingers, self.p.grasp_thumb)

    def level_held_cube(self) -> None:
        """Turn the hand so the cube in it hangs level, and re-measure where the cube sits in the hand (the
        turn moves it), so that it is set down flat and centred on cubeB."""
        pos, hand_rot = self.sim.eef_pose_base()
        self.target_rot = level_rotation(self.object_rotation_base(), self.max_level_turn) @ hand_rot
        self.in_hand = pos - self.object_base()

    def cube_b(self) -> np.ndarray:
        data = self.sim.env.sim.data
        return self.to_base(data.xpos[self.sim.env.sim.model.body_name2id(self.sim.env.cubeB.root_body)])

    def dropped(self) -> bool:
        """cubeA fell out of the hand in the carry or the lowering: its centre is below cubeB's top (it lies
        on the table or leans on cubeB; held, or set on cubeB, it is well above)."""
        cube_b_top = self.cube_b()[2] + self.sim.env.cubeB.size[2]
        return self.object_base()[2] < cube_b_top - self.drop_margin and self.retries < self.max_retries

    def after_grasp(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, phase = self.p, self.phase
        if phase == "lift":
            return self.lift_to(g + np.array([0.0, 0.0, p.lift_height]), self.grasp_pose)
        if phase in ("move", "lower") and self.dropped():
            return self.regrasp()
        if phase == "move":
            self.level_held_cube()
        above_b = self.cube_b() + self.in_hand
        if phase == "move":
            if self._dist < self.place_tolerance and self.t_phase > self.min_phase_steps:
                self.goto("lower")
            return above_b + np.array([0.0, 0.0, self.carry_height]), self.grasp_pose
        if phase == "lower":
            if self._dist < self.lower_tolerance and self.t_phase > self.min_phase_steps:
                self.goto("release")
            return above_b + np.array([0.0, 0.0, p.place_height]), self.grasp_pose
        if phase == "release":
            opened = min(1.0, self.t_phase / self.release_steps)
            # open only part way: straight fingers would sweep forward and push cubeA off cubeB
            hand = closing(self.grasp_pose, self.release_pose, opened, "linear")
            # The thumb presses cubeA's near face forward; once the fingers no longer hold the cube against
            # it, it would slide the cube forward and tip it onto cubeB's far edge. Backing the hand off as
            # the fingers open relieves it.
            backed_off = np.array([-self.release_backoff * opened, 0.0, p.place_height])
            # wait for the fingers to uncurl: still curled, any retreat drags cubeA along
            if self.t_phase >= self.release_steps and self.hand_shaped(
                self.release_pose, tolerance=self.release_open_tolerance
            ):
                self.goto("retreat")
            return above_b + backed_off, hand
        # retreat: back first, pulling the under-palm thumb off cubeA's near face, then back and up. Straight
        # up would lift cubeA's far edge with the fingertips and tip it off.
        first = self.t_phase < self.retreat_back_steps
        back = np.array(self.retreat_back) if first else np.array(self.retreat_up)
        if self.t_phase >= self.retreat_steps:
            if not self.sim.is_success() and self.restacks < self.max_restacks:
                # it fell off cubeB in the release or the retreat: pick it up again from where it lies
                self.restacks += 1
                self.first_success = None
                return self.go_around()
            self.done = True
        return self.retreat_from + back, self.release_pose
