"""Scripted top-pinch experts (GR-1 + dexterous hand), driving the env through its 12-D physical action.

Palm down (`PALM_DOWN` tilted a few degrees, turned up to 20 degrees with the cube's yaw), fingers forward,
thumb under the palm. Phases: pre (above the grasp point, hand pre-shaped) -> descend -> close (pre-shape ->
grasp pose along a sampled profile) -> lift, and for Stack: move over cubeB -> lower -> release -> retreat.
A grasp that slips on the lift is retried from above the object, up to twice; Stack also goes back for a cube
dropped in the carry (a regrasp) and, once, for one that fell off cubeB after the release. Every episode
samples its own approach offsets, speed, tilt, pre-shape, grasp pose and closing timing
(`PinchParams.sample`), so the demonstrations vary like a person's would, and the hand's closing timing is
what γ measures. Origin of the recipe: `shared/notes/gr1-scripted-expert.md` (measured at 20 Hz), re-tuned at
30 Hz.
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
    # 5-seed grids at 30 Hz: x -0.105..-0.115, z +0.055..+0.065 all succeed; x <= -0.125 tips the cube
    "fdh6": HandGrasp(x=(-0.113, -0.107), z=(0.057, 0.063), fingers=(0.6, 0.75)),
    # the Inspire's shorter fingers pinch lower and need less closure (the FDH-6 pose, z 0.06 and fingers
    # 0.7, held 1 of 12). Seeds 0-49, open hand, z ranges: 0.026-0.033 37/50, 0.033-0.040 47/50, 0.036-0.042
    # 41/50, 0.040-0.047 39/50 (the failures slip on the first lift, then run out of time on the regrasp);
    # at z 0.033-0.040, x 3 mm forward 41/50, 6 mm back 43/50, fingers 0.4-0.55 45/50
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

    def hand_shaped(self, pose: np.ndarray, tolerance: float = 0.3) -> bool:
        """The hand's joints are within `tolerance` (rad) of `pose`.

        Descending before the thumb has turned and bent under the palm drives its tip onto the object's top
        (the descent then stalls, measured). The low-gain thumb bend settles ~0.23 rad short of its command
        under gravity, hence the loose tolerance."""
        error = self.sim.hand_qpos() - self.sim.hand.normalized_to_joints(pose)
        return bool(np.abs(error).max() < tolerance)

    def hold_where_stopped(self, squeeze: float) -> np.ndarray:
        """Hand action that holds the joints where the object stopped them, plus `squeeze` (rad).

        Left driving toward the grasp pose, the low-gain fingers keep curling and roll a round object out of
        the pinch (measured: PickPlaceCan's can, NutAssemblyRound's ring)."""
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
            if dist is not None and dist < 0.02 and self.t_phase > 3 and self.hand_shaped(self.pre_shape):
                self.goto("descend")
            return target, self.pre_shape
        g = self.grasp_target()
        if phase == "descend":
            if dist is not None and dist < 0.01 and self.t_phase > 3:
                self.goto("close_wait")
            return g, self.pre_shape
        if phase == "close_wait":
            progress = (self.t_phase - p.close_delay) / p.close_steps
            if progress >= 1.0:
                self.goto("settle")
            return g, closing(self.pre_shape, self.grasp_pose, progress, p.profile)
        if phase == "settle":
            # Lifting while the fingers still close lets them push the object against the thumb and out of
            # the hand (measured: 3 of 50 Lift seeds dropped the cube this way with a fixed settle time).
            if self.hand_speed() > 0.01:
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
        if self._dist is not None and self._dist < 0.02 and self.t_phase > 3:
            self.goto("move")
        return target, hand

    def lost_grasp(self) -> bool:
        """The hand is well on its way up but the object stayed behind: it slipped, or was never held."""
        lifted = self.object_base()[2] - self.anchor[2]
        return self.t_phase > 12 and lifted < 0.01 and self.retries < self.max_retries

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

    The pinch holds cubeA pitched (6-37 degrees at the start of the carry, seeds 0-49), and pressed onto
    cubeB it pitched further (about 20 degrees when the hand opened: rendered, it sat on one edge); the carry
    turns the hand to keep the cube level (`level_held_cube`; 1-10 degrees left at the release). Seeds 0-99,
    open hand: 55/100 with the levelling, 48/100 without (0-49: 29 vs 26, 50-99: 26 vs 22); falls from cubeB
    in the release or the retreat 30 -> 19, drops in the carry 8 -> 10 (mostly the same seeds); the ready
    hand, seeds 0-49: 36/50 (was 32/50).

    Then the release: with the cube set down centred on cubeB, the thumb, its rotation at its joint limit,
    pressed cubeA's near face forward (traced, seed 24: 50 N, and 15-25 N after the fingers had opened), slid
    it forward and tipped it onto cubeB's far edge, and it fell off once the thumb let go in the retreat. The
    hand now backs off 6 mm while it opens (`release_backoff`): seeds 0-99 61/100 (0-49: 31, 50-99: 30; 10
    fixed, 4 broken), ready hand 39/50. Not kept, on 10 falling and 10 stacking seeds of 0-49: 12 mm (12/20;
    6 mm 13/20), the thumb held where the cube stopped it (12/20), that and released 6 mm higher (10/20); the
    fingers opened over 24 or 6 steps instead of 12 (12/20, 11/20).

    Recovery, as a person would: a cube dropped in the carry or the lowering (`dropped`) is picked up again
    (a regrasp, up to `max_retries` in all), and one that fell off cubeB in the release or the retreat is
    picked up and stacked again once (`max_restacks`). With the 300-step horizon these second tries ran out of
    time (seeds 0-49: 33/50, every failure at the horizon); Stack's horizon is now 500 steps (tasks.py).
    Seeds 0-49, traced to 600 steps: open hand 30/50 stacked by step 300, 41 by 500, 44 by 600; ready hand
    34, 42, 46. The 6 open-hand seeds not stacked by 600 steps had used up both regrasps. At 500 steps:
    seeds 0-49 41/50 (was 31), 50-99 38/50 (was 30), ready hand 46/50 (was 39).

    What most failures shared before the recovery (seeds 0-49, the back-off in): the hand touches cubeB before
    the carry in 26 seeds, of which 15 fail, against 4 of the 24 others. cubeB stands within 5-10 cm of cubeA
    there: in front of it the fingers' middle links close onto it, behind it the thumb, beside it the little
    finger (in the grasp; 14 seeds also brushed it on the approach). Approaching from 5 cm higher (all seeds:
    28/50; only where cubeB is near the path: 14 touching seeds 6 -> 5) removed the approach contacts, not the
    grasp ones; pinching 1 cm further back where cubeB stands in front touched it less, but stacked 62/100
    against 61.

    Before the levelling, where the 24 failures of seeds 0-49 (open hand, 26/50) happened, traced: 15 had
    cubeA on cubeB (within 2.5 cm) when the hand opened and lost it in the release (6: the uncurling fingers
    push or tip it off) or the retreat (9: the thumb, pressing on cubeA's side face or its top, stays in
    contact and drags it along); 4 dropped cubeA in the carry or the lowering; 4 used up their regrasps; 1
    ran out of time. Tried over seeds 0-49 (open hand) and not kept: the hand pressed 2 cm lower while it
    opens, then a retreat of (-3, 0, +4) cm first: 31/50, but with the ready hand 25/50 (from 32), a trade;
    added to it, tracking cubeA's in-hand offset while aligning over cubeB 23-27/50, lowering to within 4 mm
    29/50, the thumb opening with the fingers 23-29/50; the thumb swung out sideways at the release, 7 of 23
    seeds the base solved 8 of. Later, against the same 26/50: released 2 or 7 mm higher 27/50 each; the
    thumb relaxed 0.3 rad from where the cube stopped it 21/50; a retreat along the hand-cube contact
    normals 24/50, up first 20 of 45 seeds, forward first 4 of 42 (both stopped early); the wrist's yaw
    turn allowed to 35 degrees clockwise 25 of 48; the cube's quarter-turn folded to [-25, 65) degrees 28
    of 49. Outcomes are chaotic in the contacts: each variant fixes some seeds and breaks others (the
    levelling: 15 fixed, 8 broken)."""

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
    """Largest turn of the hand that levels the held cube (it pitched up to 37 degrees in the pinch)."""
    release_steps = 12
    """Control steps over which the fingers open at the release."""
    release_backoff = 0.006
    """How far (m) the hand backs off while it opens at the release, relieving the thumb's push."""
    max_restacks = 1
    """Times the hand goes back for a cube that fell off cubeB after the release (separate from the regrasps
    of a cube that slipped in the lift or was dropped in the carry)."""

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
        return hand_pose(-0.8, self.p.grasp_thumb)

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
        return self.object_base()[2] < cube_b_top - 0.005 and self.retries < self.max_retries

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
            if self._dist < 0.015 and self.t_phase > 3:
                self.goto("lower")
            return above_b + np.array([0.0, 0.0, 0.09]), self.grasp_pose
        if phase == "lower":
            if self._dist < 0.008 and self.t_phase > 3:
                self.goto("release")
            return above_b + np.array([0.0, 0.0, p.place_height]), self.grasp_pose
        if phase == "release":
            opened = min(1.0, self.t_phase / self.release_steps)
            # open only part way: straight fingers would sweep forward and push cubeA off cubeB
            hand = closing(self.grasp_pose, self.release_pose, opened, "linear")
            # The thumb presses cubeA's near face forward (traced: 20-50 N); once the fingers no longer hold
            # the cube against it, it slid the cube forward and tipped it onto cubeB's far edge. Backing the
            # hand off as the fingers open relieves it.
            backed_off = np.array([-self.release_backoff * opened, 0.0, p.place_height])
            # wait for the fingers to uncurl: still curled, any retreat drags cubeA along
            if self.t_phase >= self.release_steps and self.hand_shaped(self.release_pose, tolerance=0.35):
                self.goto("retreat")
            return above_b + backed_off, hand
        # retreat: back first, pulling the under-palm thumb off cubeA's near face, then back and up. Straight
        # up lifted cubeA's far edge with the fingertips and tipped it off (measured: 10/20 seeds vs 6/20).
        back = np.array([-0.05, 0.0, 0.015]) if self.t_phase < 15 else np.array([-0.07, 0.0, 0.12])
        if self.t_phase >= 40:
            if not self.sim.is_success() and self.restacks < self.max_restacks:
                # it fell off cubeB in the release or the retreat: pick it up again from where it lies
                self.restacks += 1
                self.first_success = None
                return self.go_around()
            self.done = True
        return self.retreat_from + back, self.release_pose
