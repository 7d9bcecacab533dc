"""`RobosuiteDexEnvConfig`: the LeRobot env type `robosuite_dex` (`lerobot-eval --env.type=robosuite_dex`).

Importing this module registers the config with LeRobot and the gym id with gymnasium; it imports neither
robosuite nor MuJoCo (the simulator is built on the env's first reset).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from lerobot_index.envs.gym_env import (
    DEFAULT_CAMERA_FOVY,
    DEFAULT_CAMERAS,
    GYM_ENV_STATE_KEY,
    GYM_HAND_HISTORY_KEY,
    GYM_ID,
)
from lerobot_index.envs.tasks import get_task
from lerobot_index.errors import require
from lerobot_index.features import HAND_DIMS, HAND_HISTORY_KEY, HAND_HISTORY_STEPS
from lerobot_index.lerobot_api import gym_settings

if GYM_ID not in gym.registry:
    gym.register(id=GYM_ID, entry_point="lerobot_index.envs.gym_env:RobosuiteDexEnv")


@EnvConfig.register_subclass("robosuite_dex")
@dataclass
class RobosuiteDexEnvConfig(EnvConfig):
    """robosuite 1.5 task with the GR-1 (fixed lower body) and a dexterous right hand, in contract units."""

    task: str | None = "Lift"
    """One of Lift, Stack, PickPlaceCan, NutAssemblyRound."""
    hand: str = "fdh6"
    """Right hand: fdh6 (Fourier FDH-6) or inspire (Inspire RH56)."""
    fps: int = 30
    """Control frequency (Hz); also the rate of rendered videos."""
    image_size: int = 128
    """Square camera resolution (pixels)."""
    use_cameras: bool = True
    """Render the two cameras (`observation.images.global` / `.wrist`); False = a state-only env that never
    renders, for policies that read the state and `observation.environment_state` alone."""
    episode_length: int | None = None
    """Control steps per episode; None = the task's default horizon at this control rate."""
    global_camera: str = DEFAULT_CAMERAS["global"]
    """robosuite camera behind `observation.images.global`."""
    wrist_camera: str = DEFAULT_CAMERAS["wrist"]
    """robosuite camera behind `observation.images.wrist`."""
    global_camera_fovy: float | None = DEFAULT_CAMERA_FOVY["global"]
    """Vertical field of view (degrees) the global camera renders with; None = the camera's own (agentview:
    45°). Evaluate with the value the dataset was converted with (`lerobot-index convert --camera-fovy`)."""
    wrist_camera_fovy: float | None = DEFAULT_CAMERA_FOVY["wrist"]
    """Vertical field of view (degrees) of the wrist camera; None = the camera's own."""
    fast_render: bool = True
    """Render without shadows, reflections, skybox and multisampling: much faster on a CPU renderer
    (converters render the same way, so dataset and eval frames match)."""
    ready_hand: bool = False
    """Start every episode with the hand pre-shaped (fingers open, thumb opposed under the palm); False = the
    hand model's open pose, as robosuite resets it. Evaluate with the setting the demonstrations had."""
    terminate_on_success: bool = True
    """End the episode at the first step the task succeeds."""
    grasp_hold_steps: int = 30
    """Consecutive grasp steps that make a secure hold (the funnel's grasp event)."""
    torso_yaw: float | None = None
    """Waist yaw held during the episode (rad); None = the task's default."""
    torso_pitch: float | None = None
    """Waist pitch (forward lean) held during the episode (rad); None = the task's default."""
    environment_state: str = "object"
    """Layout of `observation.environment_state`: "object" (robosuite's `object-state`, task-specific size)
    or "task" (16 task-agnostic values, the same on every task). Evaluate with the layout the dataset was
    converted with (`lerobot-index convert --environment-state`)."""
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        self.validate()
        size = (self.image_size, self.image_size, 3)
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(12,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(12,)),
            GYM_HAND_HISTORY_KEY: PolicyFeature(
                type=FeatureType.STATE, shape=(HAND_DIMS * HAND_HISTORY_STEPS,)
            ),
            GYM_ENV_STATE_KEY: PolicyFeature(
                type=FeatureType.ENV,
                shape=(get_task(self.task).environment_state_dim(self.environment_state),),
            ),
        }
        if self.use_cameras:
            self.features["pixels/global"] = PolicyFeature(type=FeatureType.VISUAL, shape=size)
            self.features["pixels/wrist"] = PolicyFeature(type=FeatureType.VISUAL, shape=size)
        self.features_map = {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            GYM_HAND_HISTORY_KEY: HAND_HISTORY_KEY,
            GYM_ENV_STATE_KEY: OBS_ENV_STATE,
            "pixels/global": f"{OBS_IMAGES}.global",
            "pixels/wrist": f"{OBS_IMAGES}.wrist",
        }

    def validate(self) -> None:
        """Refuse settings that would run wrong or die mid-episode, before any env is built."""
        from lerobot_index.envs.tasks import TASKS
        from lerobot_index.intent import list_hand_models

        require(self.task in TASKS, f"unknown task {self.task!r}", "--env.task", f"one of {sorted(TASKS)}")
        require(
            self.hand in list_hand_models(),
            f"unknown hand {self.hand!r}",
            "--env.hand",
            f"one of {list_hand_models()}",
        )
        require(self.fps > 0, f"fps={self.fps} must be positive", "--env.fps")
        require(
            8 <= self.image_size <= 2048,
            f"image_size={self.image_size} is not a camera size",
            "--env.image_size",
            "give the size the policy was trained on, 8-2048 pixels",
        )
        require(
            self.episode_length is None or self.episode_length > 0,
            f"episode_length={self.episode_length} must be positive",
            "--env.episode_length",
            "or leave it out for the task's horizon",
        )
        require(self.grasp_hold_steps > 0, f"grasp_hold_steps={self.grasp_hold_steps} must be positive")

    @property
    def package_name(self) -> str:
        return "lerobot_index"

    def sim_settings(self) -> dict:
        """LeRobot's gym settings, with the task's instruction as the policy's language prompt."""
        return gym_settings(self, get_task(self.task).instruction)

    def make_vector_env(self) -> gym.vector.SyncVectorEnv:
        """One env in a gymnasium vector env, as LeRobot's `rollout` takes it, keeping the env object within
        reach (`.envs[0]`) for renders and funnel records."""
        return gym.vector.SyncVectorEnv(
            [lambda: gym.make(self.gym_id, disable_env_checker=self.disable_env_checker, **self.gym_kwargs)]
        )

    @property
    def gym_id(self) -> str:
        return GYM_ID

    @property
    def gym_kwargs(self) -> dict:
        return {
            "task": self.task,
            "hand": self.hand,
            "image_size": self.image_size,
            "use_cameras": self.use_cameras,
            "episode_length": self.episode_length,
            "control_freq": self.fps,
            "global_camera": self.global_camera,
            "wrist_camera": self.wrist_camera,
            "global_camera_fovy": self.global_camera_fovy,
            "wrist_camera_fovy": self.wrist_camera_fovy,
            "fast_render": self.fast_render,
            "ready_hand": self.ready_hand,
            "environment_state": self.environment_state,
            "terminate_on_success": self.terminate_on_success,
            "grasp_hold_steps": self.grasp_hold_steps,
            "torso_yaw": self.torso_yaw,
            "torso_pitch": self.torso_pitch,
        }
