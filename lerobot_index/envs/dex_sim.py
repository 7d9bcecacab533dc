"""The robosuite simulation of one task with the GR-1 and a dexterous right hand, read in contract terms.

`DexSim` owns a robosuite env (GR1FixedLowerBody, BASIC composite controller: delta OSC_POSE arms,
JOINT_POSITION torso/head) and exposes what the wrapper, experts and converters need: the named base frame,
the measured 12-D state, the hand's fingertips and grasp point, the task object, robosuite's grasp and
success checks. It knows nothing of LeRobot or gym.

Base frame (data contract): the robot's base body `robot0_base` (fixed, world-aligned at (-0.55, 0, 0.95)).
OSC's own "base" reference is the site `robot0_right_center`, which tilts with the torso; actions are
converted between the two every step (see `actions.py`).
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_index.envs.tasks import TASK_STATE_NAMES, TaskSpec, check_environment_state, get_task
from lerobot_index.intent import get_hand_model

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: headless rendering on CPU

BASE_FRAME = "robot0_base"
OSC_FRAME_SITE = "robot0_right_center"
ROBOT = "GR1FixedLowerBody"
HAND_GRIPPERS = {
    "fdh6": ("FourierRightHand", "FourierLeftHand"),
    "inspire": ("InspireRightHand", "InspireLeftHand"),
}
FINGER_WORDS = ("index", "middle", "ring", "pinky")
TORSO_JOINTS = ("robot0_torso_waist_yaw", "robot0_torso_waist_pitch", "robot0_torso_waist_roll")
RIGHT_ARM_JOINTS = tuple(
    f"robot0_r_{j}"
    for j in (
        "shoulder_pitch",
        "shoulder_roll",
        "shoulder_yaw",
        "elbow_pitch",
        "wrist_yaw",
        "wrist_roll",
        "wrist_pitch",
    )
)
RIGHT_ARM_READY = (-0.463, -0.217, -0.022, -1.62, 1.55, -0.345, 0.771)
"""Right-arm reset pose under the leaned torso (rad): palm down, fingers forward, the grip site
about 12 cm above the table in front of the robot; robosuite adds its init noise on top."""
READY_HAND = np.array([-1.0, -1.0, -1.0, -1.0, 0.95, 1.0])
"""robosuite hand action of the reset pre-shape: fingers open, thumb turned to oppose and bent under the palm.

The low-gain thumb takes ~36 control steps to get there from the model's open hand, so an episode that
starts open spends its first second hovering while the thumb turns (the experts wait for it: descending
with the thumb still out drives its tip onto the object). Starting shaped, as a person's hand is before a
reach, removes that pause from every demonstration and rollout."""
READY_HAND_STEPS = 40
"""Control steps of the one simulation that measures the ready configuration (arm and torso held): every
hand joint is then within 0.05 rad of where it rests after 70."""
PALM_DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""Reference EEF orientation in the base frame: palm down (grip-site z = -z), fingers forward (+x).

`observation.state`'s rotation is the rotation vector of R_eef @ PALM_DOWN^T, i.e. the rotation that takes
this reference to the current orientation. Working poses sit near the reference, far from the axis-angle
flip at pi that the absolute orientation (~178 degrees from the base frame) would sit right next to."""


LIFT_GOAL_CLEARANCE = 0.06
"""Lift's goal: the cube's origin this high over the table top (robosuite counts it lifted above 0.04)."""
NUT_GOAL_HEIGHT = 0.02
"""NutAssemblyRound's goal: the nut's origin on the peg's axis this high over the table top (robosuite's
`on_peg` wants it within 3 cm of the axis and under 5 cm)."""


def _lift_goal(env) -> np.ndarray:
    goal = env.sim.data.body_xpos[env.cube_body_id].copy()
    goal[2] = env.model.mujoco_arena.table_offset[2] + LIFT_GOAL_CLEARANCE
    return goal


def _stack_goal(env) -> np.ndarray:
    # cubeA's centre resting on cubeB's top face (robosuite box sizes are half-extents)
    top = env.sim.data.body_xpos[env.cubeB_body_id].copy()
    top[2] += env.cubeA.size[2] + env.cubeB.size[2]
    return top


def _pick_place_goal(env) -> np.ndarray:
    # robosuite's own target placement in the object's bin (what its staged rewards aim at) is on the bin's
    # floor; the object's origin rests above it by its bottom offset
    goal = np.array(env.target_bin_placements[env.object_id], dtype=np.float64)
    goal[2] -= env.objects[env.object_id].bottom_offset[2]
    return goal


def _nut_goal(env) -> np.ndarray:
    goal = env.sim.data.body_xpos[env.peg2_body_id].copy()
    goal[2] = env.table_offset[2] + NUT_GOAL_HEIGHT
    return goal


_GOALS = {
    "Lift": _lift_goal,
    "Stack": _stack_goal,
    "PickPlaceCan": _pick_place_goal,
    "NutAssemblyRound": _nut_goal,
}
"""Task -> the world position the task object's origin must reach for success."""


def refresh_controllers(env) -> None:
    """Re-read every controller's joint state from the sim state just set, and re-aim its goal there.

    robosuite caches each controller's joint state: after `set_state_from_flattened` the next step would
    otherwise be computed from the previous pose.
    """
    for robot in env.robots:
        for part in robot.composite_controller.part_controllers.values():
            part.update(force=True)
        robot.composite_controller.update_state()
        robot.composite_controller.reset()


@dataclass(frozen=True)
class SimConfig:
    task: str = "Lift"
    hand: str = "fdh6"
    control_freq: int = 30
    cameras: tuple[tuple[str, str], ...] = ()
    """(role, robosuite camera name) pairs the env renders; empty = no offscreen renderer (for experts)."""
    image_size: int = 128
    offscreen: bool = False
    """An offscreen renderer even with no `cameras` (a state-only env that still renders videos)."""
    model_seed: int | None = 0
    """robosuite's env seed at construction, where it draws e.g. the Lift cube's size: fixed, so every env
    instance builds the same scene (episodes are reseeded at each reset)."""
    ready_hand: bool = False
    """Reset with the hand in `READY_HAND` (a configuration simulated once per env, then written at every
    reset); False = the hand model's open pose, as robosuite resets it."""
    fast_render: bool = True
    """Render offscreen without shadows, reflections, skybox and multisampling: much faster on a CPU
    renderer, same scene (edges aliased)."""
    torso_yaw: float | None = None
    """None = the task's default."""
    torso_pitch: float | None = None


class _MissingControllerPartFilter(logging.Filter):
    """Drops robosuite's warning that the BASIC controller config names parts GR-1's fixed lower body lacks
    ("legs", "base"): it is printed at every env build and every reset, and says nothing about our setup."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "but the robot does not have this component" not in record.getMessage()


_CONTROLLER_PART_FILTER = _MissingControllerPartFilter()


def quiet_robosuite() -> None:
    """Silence robosuite's per-reset controller warning (see `_MissingControllerPartFilter`); idempotent.
    Called wherever a GR-1 env is built, so every process that builds one (workers included) is quiet."""
    robosuite_logger = logging.getLogger("robosuite_logs")
    if _CONTROLLER_PART_FILTER not in robosuite_logger.filters:
        robosuite_logger.addFilter(_CONTROLLER_PART_FILTER)


def robosuite_make_kwargs(config: SimConfig) -> dict:
    """`suite.make(task, **kwargs)` for this config: GR-1 with the hand on the right arm, BASIC controller."""
    from robosuite import load_composite_controller_config

    if config.hand not in HAND_GRIPPERS:
        raise ValueError(f"unknown hand {config.hand!r}; known: {', '.join(HAND_GRIPPERS)}")
    camera_names = [name for _, name in config.cameras]
    kwargs = dict(
        robots=ROBOT,
        # [right, left]: a single string would put a right hand on both arms
        gripper_types=[list(HAND_GRIPPERS[config.hand])],
        controller_configs=load_composite_controller_config(controller="BASIC", robot=ROBOT),
        has_renderer=False,
        has_offscreen_renderer=bool(camera_names) or config.offscreen,
        # Cameras are rendered by `render_camera` after the step, not by robosuite's camera observables:
        # those sample at a sub-step whose phase drifts against the 30 Hz control step (16 sub-steps of 2 ms
        # vs a 33.3 ms period), so their frame is up to a step older than the state; and a render is
        # most of a CPU control step, which evaluation skips when the policy will not read the frame.
        use_camera_obs=False,
        control_freq=config.control_freq,
        horizon=100_000,  # episodes are ended by the wrapper; robosuite's own horizon never interferes
        ignore_done=True,
        hard_reset=False,
        reward_shaping=False,
    )
    if config.model_seed is not None:
        kwargs["seed"] = config.model_seed
    return kwargs


class DexSim:
    """One robosuite task env with the dexterous GR-1; reuse it across episodes (a hard reset recompiles the
    model, which is slow)."""

    def __init__(self, config: SimConfig):
        import robosuite as suite

        quiet_robosuite()
        self.config = config
        self.task: TaskSpec = get_task(config.task)
        self.hand = get_hand_model(config.hand)
        self.torso_target = np.array(
            [
                self.task.torso_yaw if config.torso_yaw is None else config.torso_yaw,
                self.task.torso_pitch if config.torso_pitch is None else config.torso_pitch,
                0.0,
            ]
        )
        self.env_kwargs = robosuite_make_kwargs(config)
        self.controller_config = self.env_kwargs["controller_configs"]
        self.env = suite.make(self.task.name, **self.env_kwargs)
        self._ready_hand_qpos: np.ndarray | None = None
        self._bind()
        self._set_reset_pose()

    @classmethod
    def attach(cls, env, hand: str, task: str | None = None) -> DexSim:
        """Read an existing robosuite env in contract terms, e.g. one rebuilt from a recording's env_info.

        Nothing about the env is changed (no reset pose, no render flags unless asked). Without a task of
        `TASKS` the object-related methods (reach, grasp, contacts) are unavailable; frames and state work.
        """
        from lerobot_index.envs.tasks import TASKS

        self = cls.__new__(cls)
        self.config = None
        self.task = TASKS.get(task) if task else None
        self.hand = get_hand_model(hand)
        self.env = env
        self.torso_target = None
        self.env_kwargs = None
        self.controller_config = None
        self._bind()
        return self

    # ---- model bookkeeping ------------------------------------------------------------------------------
    def _bind(self) -> None:
        """(Re)read names and ids that depend on the compiled model."""
        env = self.env
        model = env.sim.model
        self.robot = env.robots[0]
        self.gripper = self.robot.gripper["right"]
        self.prefix = self.gripper.naming_prefix
        self.split = dict(self.robot.composite_controller._action_split_indexes)
        self.action_dim = env.action_dim
        self.hand_qpos_adr = np.array(
            [model.jnt_qposadr[model.joint_name2id(self.prefix + j)] for j in self.hand.joint_names]
        )
        self.torso_qpos_adr = np.array([model.jnt_qposadr[model.joint_name2id(j)] for j in TORSO_JOINTS])
        self._hand_all_qpos_adr = np.array(
            [
                model.jnt_qposadr[j]
                for j in range(model.njnt)
                if (model.joint_id2name(j) or "").startswith(self.prefix)
            ]
        )
        self.tip_body_ids = np.array(
            [model.body_name2id(self.prefix + b) for b in self.hand.fingertip_frames]
        )
        self.grasp_groups = self._grasp_geom_groups()
        self._hand_geom_ids = {model.geom_name2id(g) for group in self.grasp_groups for g in group}
        if self.task is None:  # attached to an env of unknown task: no object
            return
        self.object = next(o for o in env.model.mujoco_objects if o.name == self.task.object_name)
        self.object_body_id = model.body_name2id(self.object.root_body)
        self.reach_site_id = model.site_name2id(self.task.reach_site) if self.task.reach_site else None
        self._object_geom_ids = {model.geom_name2id(g) for g in self.object.contact_geoms}
        self._reach_box_ids = self._object_boxes() if self.task.reach_to_surface else None

    def _object_boxes(self) -> np.ndarray:
        """Contact geoms of the task object, which `reach_to_surface` measures against (boxes only)."""
        import mujoco  # here, not at the top: MUJOCO_GL must be set before the first import

        ids = np.array(sorted(self._object_geom_ids))
        if not np.all(self.env.sim.model.geom_type[ids] == mujoco.mjtGeom.mjGEOM_BOX):
            raise ValueError(
                f"task {self.task.name}: reach_to_surface needs an object made of box geoms; "
                f"{self.task.object_name} has geom types {sorted(set(self.env.sim.model.geom_type[ids]))}"
            )
        return ids

    def _grasp_geom_groups(self) -> list[list[str]]:
        """[thumb collision geoms, finger collision geoms] of the right hand, from the compiled model.

        robosuite's own list for the Fourier hand names the middle proximal link twice and misses the middle
        intermediate link; deriving the groups from the bodies avoids that class of mistake for every hand.
        """
        model = self.env.sim.model
        thumb, fingers = [], []
        for g in range(model.ngeom):
            name = model.geom_id2name(g)
            if not name or not name.startswith(self.prefix) or model.geom_contype[g] == 0:
                continue
            body = model.body_id2name(model.geom_bodyid[g]).lower()
            if "thumb" in body:
                thumb.append(name)
            elif any(w in body for w in FINGER_WORDS):
                fingers.append(name)
        return [thumb, fingers]

    # ---- reset --------------------------------------------------------------------------------------------
    def _set_reset_pose(self) -> None:
        """Make robosuite's own reset (init_qpos + its init noise) start leaned, with the right hand clear.

        Leaning the upright reset pose by 0.85 rad pushes the right fingers 5 cm into the table,
        so the right arm starts from `RIGHT_ARM_READY` instead, palm down above the table; it is also the
        posture OSC's nullspace term pulls toward, which keeps the arm out of self-collision on the reach.
        """
        joints = list(self.robot.robot_joints)
        init = np.array(self.robot.init_qpos, dtype=np.float64)
        for name, value in zip(TORSO_JOINTS, self.torso_target, strict=True):
            init[joints.index(name)] = value
        for name, value in zip(RIGHT_ARM_JOINTS, RIGHT_ARM_READY, strict=True):
            init[joints.index(name)] = value
        self.robot.init_qpos = init

    def reset(self, seed: int | None) -> None:
        """robosuite's reset (object placement, init noise) from the leaned reset pose, hand ready if set."""
        if self.config.ready_hand and self._ready_hand_qpos is None:
            self._ready_hand_qpos = self._settle_ready_hand()
        if seed is not None:
            # robosuite's samplers hold a reference to env.rng: reseed it in place so they follow.
            self.env.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
        self.env.reset()
        self._bind()
        self.apply_fast_render()
        if self.config.ready_hand:
            # Written, not simulated: the state stays a rest state (zero velocities and solver warm start)
            # that robosuite's playback, which restores states[0] after its own reset, reproduces exactly.
            self.env.sim.data.qpos[self._hand_all_qpos_adr] = self._ready_hand_qpos
            self.env.sim.forward()

    def _settle_ready_hand(self) -> np.ndarray:
        """Configuration of all the hand's joints (passive ones included) held in `READY_HAND`, measured once
        by simulation from a fixed reset so every env instance starts every episode alike."""
        self.env.rng.bit_generator.state = np.random.default_rng(0).bit_generator.state
        self.env.reset()
        self._bind()
        lo, hi = self.split["right_gripper"]
        for _ in range(READY_HAND_STEPS):
            vec = self.hold_vector()  # arm: zero OSC delta; torso held
            vec[lo:hi] = READY_HAND
            self.env.step(vec)
        return self.env.sim.data.qpos[self._hand_all_qpos_adr].copy()

    def apply_fast_render(self) -> None:
        """Shadows, reflections, skybox and multisampling off in the offscreen renderer (if one exists).

        On a software (CPU) renderer each of them costs render time the policy's small frames do not need;
        multisampling costs about the same whatever the buffer size. What remains is mostly the visual
        meshes' vertex work.
        """
        ctx = getattr(self.env.sim, "_render_context_offscreen", None)
        if ctx is None or (self.config is not None and not self.config.fast_render):
            return
        import mujoco

        for flag in (
            mujoco.mjtRndFlag.mjRND_SHADOW,
            mujoco.mjtRndFlag.mjRND_REFLECTION,
            mujoco.mjtRndFlag.mjRND_SKYBOX,
        ):
            ctx.scn.flags[flag] = 0
        if ctx.con.offSamples != 0:
            # The sample count is fixed when the GL buffers are made: remake them once without samples.
            ctx.model.vis.quality.offsamples = 0
            ctx.con.free()
            ctx._set_mujoco_context_and_buffers()

    def render_camera(self, camera: str, size: int, fovy: float | None = None) -> np.ndarray:
        """Upright HWC uint8 image of `camera` in the current state (MuJoCo renders bottom row first).

        `fovy` (degrees) narrows or widens the camera's vertical field of view for this frame only; the
        model keeps its own value, so a recording's model is never changed by rendering it.
        """
        model = self.env.sim.model
        cam_id = model.camera_name2id(camera)
        own_fovy = float(model.cam_fovy[cam_id])
        if fovy is not None:
            model.cam_fovy[cam_id] = fovy
        try:
            frame = self.env.sim.render(width=size, height=size, camera_name=camera)
        finally:
            model.cam_fovy[cam_id] = own_fovy
        return np.ascontiguousarray(frame[::-1])

    # ---- frames and state ---------------------------------------------------------------------------------
    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        data = self.env.sim.data
        return data.get_body_xpos(BASE_FRAME).copy(), data.get_body_xmat(BASE_FRAME).copy()

    def osc_frame_rotation(self) -> np.ndarray:
        """OSC's input reference frame in the world, now: the site `robot0_right_center`.

        robosuite re-reads this site's pose every control step before it interprets the action
        (composite_controller.update_state), so it is a function of the state alone.
        """
        return self.env.sim.data.get_site_xmat(OSC_FRAME_SITE).copy()

    def base_to_osc(self) -> np.ndarray:
        """Rotation taking base-frame vectors to OSC-frame vectors: R_osc^T R_base."""
        _, r_base = self.base_pose()
        return self.osc_frame_rotation().T @ r_base

    def eef_pose_base(self) -> tuple[np.ndarray, np.ndarray]:
        """Grip site (OSC's controlled point) position (m) and rotation matrix in the base frame."""
        data = self.env.sim.data
        site = self.gripper.important_sites["grip_site"]
        t_base, r_base = self.base_pose()
        pos = r_base.T @ (data.get_site_xpos(site) - t_base)
        return pos, r_base.T @ data.get_site_xmat(site)

    def hand_qpos(self) -> np.ndarray:
        """Measured angles (rad) of the 6 actuated hand joints, in the hand model's joint order."""
        return self.env.sim.data.qpos[self.hand_qpos_adr].copy()

    def state(self) -> np.ndarray:
        """The contract's 12-D `observation.state`: [eef_pos (m), eef_rotvec (rad), q_hand (rad)].

        Position and rotation in the base frame; the rotation relative to `PALM_DOWN` (see there).
        """
        pos, rot = self.eef_pose_base()
        rotvec = Rotation.from_matrix(rot @ PALM_DOWN.T).as_rotvec()
        return np.concatenate([pos, rotvec, self.hand_qpos()]).astype(np.float32)

    def torso_qpos(self) -> np.ndarray:
        return self.env.sim.data.qpos[self.torso_qpos_adr].copy()

    # ---- hand and object geometry ------------------------------------------------------------------------
    def fingertips_world(self) -> np.ndarray:
        data = self.env.sim.data
        rot = data.xmat[self.tip_body_ids].reshape(-1, 3, 3)
        return data.xpos[self.tip_body_ids] + np.einsum("fij,fj->fi", rot, self.hand.fingertip_offsets)

    def grasp_point(self) -> np.ndarray:
        """The hand's grasp point: midpoint of the thumb tip and the mean fingertip (world, m)."""
        tips = self.fingertips_world()
        return 0.5 * (tips[0] + tips[1:].mean(axis=0))

    def object_point(self) -> np.ndarray:
        data = self.env.sim.data
        if self.reach_site_id is not None:
            return data.site_xpos[self.reach_site_id].copy()
        return data.xpos[self.object_body_id].copy()

    def reach_distance(self) -> float:
        """Distance (m) from the grasp point to the object point, or to the nearest point of the object's
        boxes for a `reach_to_surface` task (0 inside one)."""
        if self._reach_box_ids is None:
            return float(np.linalg.norm(self.grasp_point() - self.object_point()))
        data, ids = self.env.sim.data, self._reach_box_ids
        rot = data.geom_xmat[ids].reshape(-1, 3, 3)
        local = np.einsum("gji,gj->gi", rot, self.grasp_point() - data.geom_xpos[ids])  # R^T (p - c)
        half = self.env.sim.model.geom_size[ids]
        return float(np.linalg.norm(local - np.clip(local, -half, half), axis=-1).min())

    def is_grasping(self) -> bool:
        """robosuite's `_check_grasp`: a thumb geom and a finger geom both touch the task object."""
        return bool(self.env._check_grasp(gripper=self.grasp_groups, object_geoms=self.object))

    def hand_object_contacts(self) -> int:
        """Number of active contacts between any hand collision geom and the task object."""
        hand, obj = self._hand_geom_ids, self._object_geom_ids
        count = 0
        for c in self.env.sim.data.contact[: self.env.sim.data.ncon]:
            if (c.geom1 in hand and c.geom2 in obj) or (c.geom2 in hand and c.geom1 in obj):
                count += 1
        return count

    def is_success(self) -> bool:
        return bool(self.env._check_success())

    def object_state(self) -> np.ndarray:
        """robosuite's own `object-state` observable in the current state (float32).

        The task objects' world poses (position m, quaternion xyzw) and their offsets to each gripper, in
        the order robosuite concatenates them (`object_state_names`); what robomimic stores as `obs/object`.
        Computed from the state by robosuite's sensor functions, as `_get_observations(force_update=True)`
        would, but without touching the observables: forcing them marks them sampled, so the observation
        robosuite's next `step()` returns would lag.
        """
        values = self._object_sensor_values()
        return np.concatenate([np.ravel(v) for v in values.values()]).astype(np.float32)

    def object_state_names(self) -> list[str]:
        """One name per `object_state()` value: `<robosuite observable>_<index>`."""
        return [f"{n}_{i}" for n, v in self._object_sensor_values().items() for i in range(np.size(v))]

    def task_state(self) -> np.ndarray:
        """The task-agnostic environment state: the same `TASK_STATE_NAMES` for every task (float32).

        robosuite's `object-state` differs in size and meaning between tasks (Lift 13 values, Stack 29), so
        one policy over several tasks cannot read it; this vector describes any pick-and-place task the same
        way, in the base frame: the task object's position (m) and quaternion (x, y, z, w, robosuite's
        order), the reach vector (object reach point minus the palm's grip site, OSC's controlled point, as
        robosuite's `gripper_to_<object>` offsets), the goal position (where the object's origin must go,
        `_GOALS`) and goal minus object.
        """
        data = self.env.sim.data
        t_base, r_base = self.base_pose()
        to_base = r_base.T
        obj = to_base @ (data.xpos[self.object_body_id] - t_base)
        quat_wxyz = data.xquat[self.object_body_id]
        quat = Rotation.from_matrix(to_base @ Rotation.from_quat(quat_wxyz, scalar_first=True).as_matrix())
        # From the palm's grip site, not the funnel's finger-based grasp point: the reach an arm policy servos
        # on must not move when the hand opens or closes.
        eef, _ = self.eef_pose_base()
        reach = to_base @ (self.object_point() - t_base) - eef
        goal = to_base @ (_GOALS[self.task.name](self.env) - t_base)
        return np.concatenate([obj, quat.as_quat(), reach, goal, goal - obj]).astype(np.float32)

    def environment_state(self, layout: str) -> np.ndarray:
        """The env's `environment_state` in `layout`: `object_state()` or `task_state()`."""
        return self.task_state() if check_environment_state(layout) == "task" else self.object_state()

    def environment_state_names(self, layout: str) -> list[str]:
        """One name per `environment_state(layout)` value."""
        return (
            list(TASK_STATE_NAMES) if check_environment_state(layout) == "task" else self.object_state_names()
        )

    def _object_sensor_values(self) -> dict[str, np.ndarray]:
        # Every enabled sensor, inactive ones included: object sensors read others from the cache (PickPlace
        # and NutAssembly: each gripper's inverse pose, an enabled but inactive sensor, and the object's own
        # pose, which comes *after* the object-to-gripper offsets in robosuite's order). robosuite's env keeps
        # its cache between steps, so there the offsets read the previous update's object pose; here a
        # second pass gives them this state's. The values are the active object sensors', robosuite's
        # `object-state`.
        sensors = [(n, o) for n, o in self.env._observables.items() if o.is_enabled()]
        cache: dict[str, np.ndarray] = {}
        for _ in range(2):
            for name, observable in sensors:
                cache[name] = np.array(observable._sensor(cache))
        return {n: cache[n] for n, o in sensors if o.is_active() and o.modality == "object"}

    # ---- stepping ------------------------------------------------------------------------------------------
    def hold_vector(self) -> np.ndarray:
        """robosuite action holding still: torso at its target, head and left arm put, left hand open.

        The right arm and right hand slices are left at zero for the caller to fill.
        """
        vec = np.zeros(self.action_dim)
        lo, hi = self.split["torso"]
        # JOINT_POSITION delta, output ±0.5 rad: a = error / 0.5 sets the goal straight on the target.
        vec[lo:hi] = np.clip((self.torso_target - self.torso_qpos()) / 0.5, -1.0, 1.0)
        lo, hi = self.split["left_gripper"]
        vec[lo:hi] = -1.0  # hand action 0 would be half closed
        return vec

    def step(self, robosuite_action: np.ndarray) -> dict:
        obs, _, _, _ = self.env.step(robosuite_action)
        return obs

    def close(self) -> None:
        self.env.close()
