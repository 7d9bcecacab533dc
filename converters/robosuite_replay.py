"""robosuite `demo.hdf5` episodes -> contract frames, by replaying the recorded states.

As robosuite's own `playback_demonstrations_from_hdf5.py` does: the env is rebuilt from the file's
`env_info` alone (its robots, grippers, controller configs and control rate, never our defaults), each demo's
`model_file` goes through robosuite's `edit_model_xml` (asset paths of the recording machine -> this
install) into `reset_from_xml_string`, then every recorded state is set and the cameras rendered. The
state is exact; nothing is stepped except, for absolute controllers, once past the last state.

Actions (contract: 12-D physical, EEF deltas in the base frame `robot0_base`):
- delta OSC_POSE arm (robosuite's default, our experts): the recorded input scaled by the controller's
  `output_max` and rotated from OSC's frame (the `robot0_right_center` site at that state) to the base
  frame: exactly the command the controller applied (`ActionMapper.from_robosuite`);
- any other arm controller (absolute OSC, IK, joint control): there is no delta to scale, so the EEF delta
  is the measured pose change between consecutive states, Δp = p[t+1] − p[t], Δr = log(R[t+1] R[t]ᵀ) in
  the base frame (left-applied, like the delta OSC); the state after the last action comes from one
  simulator step of that action.
The hand targets come from the recorded hand input through the hand model's joint ranges either way.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from lerobot_index.converters.problems import EpisodeError
from lerobot_index.converters.sources import SourceFile, check_lengths, check_range, read_numeric
from scipy.spatial.transform import Rotation

from lerobot_index.envs.actions import ActionMapper
from lerobot_index.envs.dex_sim import DexSim, quiet_robosuite, refresh_controllers

ARM = "right"
GRIPPER_TO_HAND = {"FourierRightHand": "fdh6", "InspireRightHand": "inspire"}
DEFAULT_GRIPPERS = {
    robot: "FourierRightHand" for robot in ("GR1", "GR1FixedLowerBody", "GR1FloatingBody", "GR1ArmsOnly")
}
"""The right gripper robosuite 1.5 gives each GR-1 variant by default (`default_gripper` of its model),
for reading robomimic files where robosuite is not installed."""
ROBOSUITE_DEFAULT_CONTROL_FREQ = 20
"""robosuite's `control_freq` default: a recording whose env_info omits it ran at this rate."""


def recorded_gripper(env_kwargs: dict, arm_index: int = 0) -> str | None:
    """The robosuite gripper class on the recording's right arm. A recording that names none, or
    "default" (robosuite's own `collect_human_demonstrations.py` records no `gripper_types`), has the
    robot's default gripper: on the GR-1, the Fourier hands. None when neither tells."""
    grippers = env_kwargs.get("gripper_types", "default")
    if isinstance(grippers, list):  # one entry per robot
        grippers = grippers[0] if grippers else "default"
    if isinstance(grippers, list):  # per-arm list [right, left]
        grippers = grippers[arm_index] if grippers else "default"
    if grippers not in (None, "default"):
        return str(grippers)
    robots = env_kwargs.get("robots")
    robot = robots[0] if isinstance(robots, list) and robots else robots
    try:
        from robosuite.models.robots.robot_model import REGISTERED_ROBOTS
    except ImportError:  # no simulator: only what the file names can tell
        return DEFAULT_GRIPPERS.get(str(robot))
    model = REGISTERED_ROBOTS.get(str(robot))
    return model().default_gripper.get(ARM) if model is not None else None


def is_robosuite_gripper(name: str | None) -> bool:
    """Whether robosuite defines a gripper of this name (then the recording says for sure what it is)."""
    try:
        from robosuite.models.grippers import GRIPPER_MAPPING
    except ImportError:
        return name in GRIPPER_TO_HAND
    return name is not None and name in GRIPPER_MAPPING


def hand_of(env_kwargs: dict, arm_index: int = 0) -> str | None:
    """Our hand model id for the recording's right gripper (see `recorded_gripper`), or None if that is
    not a hand we model."""
    return GRIPPER_TO_HAND.get(recorded_gripper(env_kwargs, arm_index))


def recording_fps(env_kwargs: dict) -> int:
    return int(env_kwargs.get("control_freq", ROBOSUITE_DEFAULT_CONTROL_FREQ))


@dataclass(frozen=True)
class ActionLayout:
    """Where the right arm and hand sit in a recording's robosuite action vector, and its limits."""

    dim: int
    arm: tuple[int, int]
    hand: tuple[int, int]
    low: np.ndarray
    high: np.ndarray
    arm_is_delta_osc: bool
    arm_controller: str


class RobosuiteReplayer:
    """One rebuilt robosuite env for one recording file; replays its demos as contract frames."""

    def __init__(
        self,
        source: SourceFile,
        hand: str,
        cameras: dict[str, str],
        image_size: int,
        camera_fovy: dict[str, float | None] | None = None,
    ):
        import robosuite as suite

        quiet_robosuite()
        self.source = source
        self.cameras = dict(cameras)
        self.image_size = image_size
        self.camera_fovy = dict(camera_fovy or {})
        kwargs = {
            **source.env_kwargs,
            "has_renderer": False,
            "has_offscreen_renderer": bool(cameras),
            "use_camera_obs": False,
            "ignore_done": True,
        }
        self.env = suite.make(source.env_name, **kwargs)
        self.env.reset()
        self.sim = DexSim.attach(self.env, hand, source.env_name)
        self.layout = self._layout()
        self.mapper = (
            ActionMapper(
                self.sim.hand, self.env.robots[0].composite_controller.part_controllers[ARM].output_max
            )
            if self.layout.arm_is_delta_osc
            else ActionMapper(self.sim.hand, np.ones(6))
        )

    def _layout(self) -> ActionLayout:
        robot = self.env.robots[0]
        controller = robot.composite_controller
        split = dict(controller._action_split_indexes)
        if ARM not in split or f"{ARM}_gripper" not in split:
            raise EpisodeError("env_info", f"robot has no '{ARM}' arm with a gripper (parts: {list(split)})")
        arm = controller.part_controllers[ARM]
        delta_osc = type(arm).__name__ == "OperationalSpaceController" and arm.input_type == "delta"
        if delta_osc and not (np.allclose(arm.input_max, 1.0) and np.allclose(arm.input_min, -1.0)):
            delta_osc = False  # unusual input scaling: fall back to the measured deltas
        low, high = self.env.action_spec
        return ActionLayout(
            dim=int(self.env.action_dim),
            arm=tuple(split[ARM]),
            hand=tuple(split[f"{ARM}_gripper"]),
            low=np.asarray(low, dtype=np.float64),
            high=np.asarray(high, dtype=np.float64),
            arm_is_delta_osc=delta_osc,
            arm_controller=f"{type(arm).__name__}({getattr(arm, 'input_type', '?')})",
        )

    # ---- validation (no simulation) --------------------------------------------------------------------
    def read_demo(self, demo) -> tuple[np.ndarray, np.ndarray]:
        """(states, actions) of a demo group, checked; EpisodeError names the field at fault."""
        if "model_file" not in demo.attrs:
            raise EpisodeError("model_file", "attribute missing (the demo's MJCF)")
        states = read_numeric(demo, "states", 2)
        actions = read_numeric(demo, "actions", 2)
        check_lengths({"states": len(states), "actions": len(actions)})
        if actions.shape[1] != self.layout.dim:
            raise EpisodeError(
                "actions",
                f"has {actions.shape[1]} dims per step; the recording's env takes {self.layout.dim}",
            )
        check_range(actions, self.layout.low, self.layout.high)
        return states, actions

    def hand_targets(self, actions: np.ndarray) -> np.ndarray:
        """The 6 commanded hand joint angles (rad) of each recorded action."""
        lo, hi = self.layout.hand
        return self.sim.hand.normalized_to_joints(np.clip(actions[:, lo:hi], -1.0, 1.0))

    # ---- replay ------------------------------------------------------------------------------------------
    def load(self, demo, states: np.ndarray) -> None:
        """reset -> edit_model_xml -> reset_from_xml_string -> first state (robosuite's playback)."""
        self.env.reset()
        try:
            xml = self.env.edit_model_xml(demo.attrs["model_file"])
            self.env.reset_from_xml_string(xml)
        except Exception as err:  # MuJoCo's XML / asset errors have no common base class
            raise EpisodeError("model_file", f"MuJoCo could not load the demo's model ({err})") from err
        self.env.sim.reset()
        self.sim = DexSim.attach(self.env, self.sim.hand.name, self.source.env_name)
        self.sim.apply_fast_render()
        size = self.env.sim.get_state().flatten().size
        if states.shape[1] != size:
            raise EpisodeError("states", f"{states.shape[1]} values per step; the demo's model has {size}")
        known = list(self.env.sim.model.camera_names)
        missing = [c for c in self.cameras.values() if c not in known]
        if missing:
            raise EpisodeError("cameras", f"{missing} not in the recording's model; its cameras: {known}")

    def _set(self, state: np.ndarray) -> None:
        self.env.sim.set_state_from_flattened(state)
        self.env.sim.forward()

    def kinematics(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(observation.state (T, 12), 12-D physical actions (T, 12)) from the states, no rendering."""
        length = len(states)
        obs_state = np.zeros((length, 12), dtype=np.float32)
        base_to_osc = np.zeros((length, 3, 3))
        poses = []
        for t in range(length):
            self._set(states[t])
            obs_state[t] = self.sim.state()
            base_to_osc[t] = self.sim.base_to_osc()
            poses.append(self.sim.eef_pose_base())
        a_lo, a_hi = self.layout.arm
        h_lo, h_hi = self.layout.hand
        physical = np.zeros((length, 12), dtype=np.float32)
        if self.layout.arm_is_delta_osc:
            for t in range(length):
                physical[t] = self.mapper.from_robosuite(
                    actions[t, a_lo:a_hi], actions[t, h_lo:h_hi], base_to_osc[t]
                )
            return obs_state, physical
        poses.append(self._pose_after(states[-1], actions[-1]))
        for t in range(length):
            (p0, r0), (p1, r1) = poses[t], poses[t + 1]
            physical[t, :3] = p1 - p0
            physical[t, 3:6] = Rotation.from_matrix(r1 @ r0.T).as_rotvec()
        physical[:, 6:] = self.hand_targets(actions)
        return obs_state, physical

    def object_states(self, states: np.ndarray, layout: str = "object") -> np.ndarray:
        """The environment state at every recorded state (T, n), no rendering: robosuite's `object-state`
        observable (layout "object") or `DexSim.task_state()` (layout "task")."""
        values = []
        for state in states:
            self._set(state)
            values.append(self.sim.environment_state(layout))
        return np.stack(values)

    def object_state_names(self, demo, layout: str = "object") -> list[str]:
        """One name per `object_states` value (from the recording's env; the same for each of its demos)."""
        return self.sim.environment_state_names(layout)

    def _pose_after(self, state: np.ndarray, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """EEF pose one control step after `state` under `action` (controllers refreshed from the state)."""
        self._set(state)
        refresh_controllers(self.env)
        self.env.step(action)
        return self.sim.eef_pose_base()

    def frames(self, states: np.ndarray) -> Iterator[dict[str, np.ndarray]]:
        """Upright HWC uint8 images per camera role for every state, rendered one state at a time."""
        size = self.image_size
        for state in states:
            self._set(state)
            yield {
                role: self.sim.render_camera(cam, size, self.camera_fovy.get(role))
                for role, cam in self.cameras.items()
            }

    def close(self) -> None:
        self.env.close()
