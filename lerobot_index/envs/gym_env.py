"""`RobosuiteDexEnv`: a gymnasium env of one task, speaking the data contract, for LeRobot's eval loop.

Observation: `pixels/{global,wrist}` (HWC uint8, upright), `agent_pos` (12-D state), `hand_history` (18-D:
the last 3 measured hand states, oldest first, edge-padded at reset), `environment_state` (layout
"object": robosuite's `object-state`, the task objects' poses; layout "task": the 16 task-agnostic values of
`TASK_STATE_NAMES`; for policies trained on datasets converted with that layout; LeRobot maps it to
`observation.environment_state`). Action: the 12-D physical action.
`info` carries the funnel events of the step (reach, grasp, grasp_held, is_success), the grasp-point to
object distance, hand-object contact count, EEF position and how many action components were clipped.
The simulator is created lazily on the first `reset()`, so async vector-env workers build their own.
"""

from __future__ import annotations

from collections import deque
from typing import ClassVar

import gymnasium as gym
import numpy as np

from lerobot_index.envs.actions import ACTION_DIM, ActionMapper
from lerobot_index.envs.funnel import GRASP_HOLD_STEPS, REACH_TOLERANCE_M, FunnelTracker
from lerobot_index.envs.tasks import check_environment_state, get_task
from lerobot_index.features import HAND_DIMS, HAND_HISTORY_STEPS, HAND_SLICE

# agentview keeps the object in view with the torso leaned (the head camera robot0_robotview loses it);
# the wrist camera sees the object through the approach and grasp (checked on renders of an approach).
DEFAULT_CAMERAS = {"global": "agentview", "wrist": "robot0_eye_in_right_hand"}
# Per-role vertical field of view (degrees) to render with; None = the camera's own (agentview: 45°, where
# the Lift cube spans ~3 px of a 64² frame; 25° frames just the workspace at ~8 px).
DEFAULT_CAMERA_FOVY: dict[str, float | None] = {"global": None, "wrist": None}
GYM_HAND_HISTORY_KEY = "hand_history"
"""The gym observation's hand history (`HAND_HISTORY_KEY` in LeRobot's batches)."""
GYM_ENV_STATE_KEY = "environment_state"
"""The gym observation's environment state (`OBS_ENV_STATE` in LeRobot's batches)."""
# The namespace is the package that registers the id on import, as LeRobot 0.7 resolves a missing id (gym
# namespaces may not contain ".").
GYM_ID = "lerobot_index/RobosuiteDex-v0"


class RobosuiteDexEnv(gym.Env):
    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        task: str = "Lift",
        hand: str = "fdh6",
        image_size: int = 128,
        episode_length: int | None = None,
        control_freq: int = 30,
        global_camera: str | None = DEFAULT_CAMERAS["global"],
        wrist_camera: str | None = DEFAULT_CAMERAS["wrist"],
        global_camera_fovy: float | None = DEFAULT_CAMERA_FOVY["global"],
        wrist_camera_fovy: float | None = DEFAULT_CAMERA_FOVY["wrist"],
        use_cameras: bool = True,
        environment_state: str = "object",
        fast_render: bool = True,
        ready_hand: bool = False,
        terminate_on_success: bool = True,
        grasp_hold_steps: int = GRASP_HOLD_STEPS,
        torso_yaw: float | None = None,
        torso_pitch: float | None = None,
        render_mode: str = "rgb_array",
    ):
        super().__init__()
        self.task_spec = get_task(task)
        self.hand_name = hand
        self.image_size = image_size
        self.control_freq = control_freq
        cameras = {"global": global_camera, "wrist": wrist_camera}
        self.cameras = {role: cam for role, cam in cameras.items() if cam} if use_cameras else {}
        # What `render()` shows (videos): the global camera, rendered on demand when no camera is observed.
        self.video_camera = global_camera or wrist_camera
        self.camera_fovy = {"global": global_camera_fovy, "wrist": wrist_camera_fovy}
        self.fast_render = fast_render
        self.ready_hand = ready_hand
        self.terminate_on_success = terminate_on_success
        self.torso = (torso_yaw, torso_pitch)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": control_freq}
        # seconds of the task's 30 Hz horizon, at this control rate
        self._max_episode_steps = episode_length or round(self.task_spec.horizon * control_freq / 30)
        self.environment_state = check_environment_state(environment_state)
        self.task_description = self.task_spec.instruction
        self.task = self.task_spec.name
        self.funnel = FunnelTracker(grasp_hold_steps)

        pixel_space = gym.spaces.Box(0, 255, (image_size, image_size, 3), dtype=np.uint8)
        spaces = {
            "agent_pos": gym.spaces.Box(-np.inf, np.inf, (12,), dtype=np.float32),
            GYM_HAND_HISTORY_KEY: gym.spaces.Box(
                -np.inf, np.inf, (HAND_DIMS * HAND_HISTORY_STEPS,), dtype=np.float32
            ),
            GYM_ENV_STATE_KEY: gym.spaces.Box(
                -np.inf, np.inf, (self.task_spec.environment_state_dim(environment_state),), dtype=np.float32
            ),
        }
        if self.cameras:
            spaces["pixels"] = gym.spaces.Dict({role: pixel_space for role in self.cameras})
        self.observation_space = gym.spaces.Dict(spaces)
        self.action_space = gym.spaces.Box(-np.inf, np.inf, (ACTION_DIM,), dtype=np.float32)
        self._sim = None
        self._render_next_step = True
        self._mapper: ActionMapper | None = None
        self._history: deque = deque(maxlen=HAND_HISTORY_STEPS)
        self._frames: dict[str, np.ndarray] = {}
        self._steps = 0
        self._clipped_total = 0
        self._seed: int | None = None
        self._episode_steps: list[dict] = []
        self._finished: list[dict] = []
        self.last_robosuite_action: np.ndarray | None = None

    # ---- lazy simulator ---------------------------------------------------------------------------------
    @property
    def sim(self):
        if self._sim is None:
            from lerobot_index.envs.dex_sim import DexSim, SimConfig

            self._sim = DexSim(
                SimConfig(
                    task=self.task_spec.name,
                    hand=self.hand_name,
                    control_freq=self.control_freq,
                    cameras=tuple(self.cameras.items()),
                    image_size=self.image_size,
                    offscreen=bool(self.video_camera),
                    fast_render=self.fast_render,
                    ready_hand=self.ready_hand,
                    torso_yaw=self.torso[0],
                    torso_pitch=self.torso[1],
                )
            )
            self._mapper = ActionMapper.from_controller_config(self._sim.hand, self._sim.controller_config)
        return self._sim

    @property
    def mapper(self) -> ActionMapper:
        _ = self.sim
        return self._mapper

    # ---- gym API -------------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**31 - 1))
        self._render_next_step = True
        self.sim.reset(seed)
        self._seed = seed
        self._episode_steps = []
        self.funnel.reset()
        self._steps = 0
        self._clipped_total = 0
        self._history.clear()
        obs = self._observation(reset=True)
        # The episode's initial condition, before any action: what a controlled comparison holds fixed.
        self._initial = {
            "state": [round(float(x), 6) for x in obs["agent_pos"]],
            "object_pos": [round(float(x), 6) for x in self.sim.object_point()],
        }
        return obs, {"is_success": False, "seed": seed, "task": self.task}

    def step(self, action):
        # Validate before anything reaches MuJoCo: wrong shape / NaN / Inf raise ValueError.
        action = ActionMapper.validate(np.asarray(action, dtype=np.float64).reshape(-1))
        sim = self.sim
        mapped = self.mapper.to_robosuite(action, sim.base_to_osc())
        vec = sim.hold_vector()
        vec[slice(*sim.split["right"])] = mapped.arm
        vec[slice(*sim.split["right_gripper"])] = mapped.hand
        self.last_robosuite_action = vec  # what env.step received: the recorders store it
        sim.step(vec)
        self._steps += 1
        self._clipped_total += mapped.clipped

        success = sim.is_success()
        distance = sim.reach_distance()
        funnel = self.funnel.update(distance < REACH_TOLERANCE_M, sim.is_grasping(), success)
        obs = self._observation(render=self._render_next_step)
        self._render_next_step = True  # a skip is asked for one step at a time
        # A success during a grasp still being counted keeps the episode going until the hold is decided
        # (held for grasp_hold_steps, or let go), so the funnel's grasp event is never cut off by the end.
        hold_pending = funnel["grasp"] and not funnel["grasp_held"]
        terminated = bool(self.funnel.episode.succeeded and self.terminate_on_success and not hold_pending)
        truncated = self._steps >= self._max_episode_steps
        info = {
            **funnel,
            "task": self.task,
            "reach_distance": distance,
            "contacts": sim.hand_object_contacts(),
            "eef_pos": obs["agent_pos"][:3].copy(),
            "action_clipped": mapped.clipped,
            "action_clipped_total": self._clipped_total,
        }
        self._episode_steps.append(
            {
                "step": self._steps - 1,
                "reach_distance": round(distance, 5),
                "contacts": info["contacts"],
                "grasp": funnel["grasp"],
                "is_success": funnel["is_success"],
                "eef_pos": [round(float(x), 5) for x in info["eef_pos"]],
                "hand_q": [round(float(x), 4) for x in obs["agent_pos"][HAND_SLICE]],
                "action_clipped": mapped.clipped,
            }
        )
        if terminated or truncated:
            info["episode_funnel"] = self.funnel.episode.to_dict()
            # Kept past the vector env's autoreset, for evaluation loops that want every step.
            self._finished.append(
                {
                    "seed": self._seed,
                    "task": self.task,
                    "funnel": info["episode_funnel"],
                    "initial": self._initial,
                    "steps": self._episode_steps,
                }
            )
        return obs, float(success), terminated, truncated, info

    def skip_next_render(self) -> None:
        """The next `step()` renders no camera and repeats the last frames in `pixels`.

        For evaluation loops that know the policy will not read that observation's images (a chunking
        policy between model calls): rendering is most of a CPU control step. Everything else in the
        observation and `info` stays exact.
        """
        self._render_next_step = False

    def pop_finished_episodes(self) -> list[dict]:
        """Per-step records (reach distance, contacts, grasp, EEF position, ...) of the episodes finished
        since the last call, with their seed and funnel events. Survives gymnasium's autoreset."""
        finished, self._finished = self._finished, []
        return finished

    def _observation(self, reset: bool = False, render: bool = True) -> dict:
        state = self.sim.state()
        hand = state[HAND_SLICE]
        if reset:
            self._history.extend([hand] * HAND_HISTORY_STEPS)  # edge padding at the episode start
        else:
            self._history.append(hand)
        obs = {
            "agent_pos": state,
            GYM_HAND_HISTORY_KEY: np.concatenate(list(self._history)).astype(np.float32),
            GYM_ENV_STATE_KEY: self.sim.environment_state(self.environment_state),
        }
        if self.cameras:
            if render or reset:
                self._frames = {
                    role: self.sim.render_camera(cam, self.image_size, self.camera_fovy[role])
                    for role, cam in self.cameras.items()
                }
            obs["pixels"] = dict(self._frames)
        return obs

    def render(self):
        if "global" in self._frames:
            return self._frames["global"]
        if not self.cameras and self.video_camera:  # a state-only env renders only what is asked for
            return self.sim.render_camera(self.video_camera, self.image_size, self.camera_fovy["global"])
        return np.zeros((self.image_size, self.image_size, 3), dtype=np.uint8)

    def close(self):
        if self._sim is not None:
            self._sim.close()
            self._sim = None
