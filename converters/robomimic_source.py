"""robomimic-style HDF5 episodes -> contract frames.

robomimic files hold what was observed: `data/demo_i/obs/<key>` (images already rendered, upright, as
robomimic's env wrapper stores them), `actions` (robosuite's input vector), optionally `next_obs/`, and,
when written by robomimic's own `dataset_states_to_obs.py`, the simulator `states` and `model_file` with
the controller config in `env_args`. Images are taken exactly as stored; nothing is re-rendered or resized.

With robosuite installed and the states stored, `RobomimicReplay` reads the kinematics exactly as a robosuite
recording is read (`robosuite_replay.py`: the recorded controller, commanded EEF deltas, base-frame poses
from the states). Otherwise `RobomimicReader` reads the observations alone:

- `observation.state`: the grip site pose in the base frame, from robosuite's
  `robot0_base_to_{arm_}eef_pos` / `..._eef_quat_site` observables when present, else the world-frame
  `robot0_{arm_}eef_pos` / `eef_quat_site` (or `eef_quat`) expressed in the base frame given by
  `robot0_base_pos` / `robot0_base_quat`; rotation as in `DexSim.state` (relative to `PALM_DOWN`). Hand:
  the actuated joints picked out of `robot0_{arm_}gripper_qpos` (all of the gripper's joints, MJCF order).
- action: observations carry no controller frame, so the EEF delta is the measured pose change between
  consecutive steps (as for absolute-controller robosuite recordings), the last step's from `next_obs`
  when stored, else zero; the hand targets come from the recorded hand input (`hand_action_slice`). A
  delta controller's commands are larger than the motion they cause (robosuite's OSC realises a fraction
  of each per step), so these actions are a fallback, and the conversion report says which was used.
"""

from __future__ import annotations

from collections.abc import Iterator

import h5py
import numpy as np
from lerobot_index.converters.problems import EpisodeError
from lerobot_index.converters.sources import SourceFile, check_lengths, check_range, read_numeric
from scipy.spatial.transform import Rotation

from lerobot_index.envs.dex_sim import PALM_DOWN
from lerobot_index.envs.tasks import check_environment_state
from lerobot_index.intent import get_hand_model

HAND_SLICE_BY_ACTION_DIM = {12: (6, 12), 30: (18, 24)}
"""Where the right hand sits in robosuite's action vector: a single arm + hand (12-D) and the GR-1 with the
BASIC composite controller (right, left, torso, head, right hand, left hand: 30-D)."""


def _first_present(obs: h5py.Group, names: list[str]) -> str | None:
    return next((n for n in names if n in obs), None)


class RobomimicReader:
    """Reads a robomimic file's demos as contract frames from their observations alone; `cameras` maps
    role -> robomimic camera name."""

    actions_from = "measured (pose changes between stored observations: no simulator states replayed)"

    def __init__(
        self,
        source: SourceFile,
        hand: str,
        cameras: dict[str, str],
        hand_action_slice: tuple[int, int] | None = None,
    ):
        self.source = source
        self.hand = get_hand_model(hand)
        self.cameras = dict(cameras)
        self.hand_action_slice = hand_action_slice

    def _hand_slice(self, action_dim: int) -> tuple[int, int]:
        if self.hand_action_slice is not None:
            return self.hand_action_slice
        if action_dim not in HAND_SLICE_BY_ACTION_DIM:
            raise EpisodeError(
                "actions",
                f"{action_dim}-D actions: cannot tell where the hand input sits; pass --hand-action-slice",
            )
        return HAND_SLICE_BY_ACTION_DIM[action_dim]

    def read_images(self, demo: h5py.Group) -> tuple[dict[str, str], dict[str, int]]:
        """(role -> `obs` key of each camera, the per-step lengths of the images and actions), checked."""
        if "obs" not in demo or not isinstance(demo["obs"], h5py.Group):
            raise EpisodeError("obs", "group missing")
        obs = demo["obs"]
        images = {}
        for role, cam in self.cameras.items():
            key = f"{cam}_image"
            if key not in obs:
                available = sorted(k[: -len("_image")] for k in obs if k.endswith("_image"))
                raise EpisodeError(f"obs/{key}", f"missing (camera {cam!r} for {role}); stored: {available}")
            dset = obs[key]
            if dset.dtype != np.uint8 or dset.ndim != 4 or dset.shape[-1] != 3:
                raise EpisodeError(f"obs/{key}", f"{dset.dtype} {dset.shape}, expected uint8 (T, H, W, 3)")
            images[role] = key
        return images, {f"obs/{k}": len(obs[k]) for k in images.values()}

    def read_demo(self, demo: h5py.Group) -> dict:
        """Everything but the images, checked; EpisodeError names the field at fault."""
        images, lengths = self.read_images(demo)
        obs = demo["obs"]
        actions = read_numeric(demo, "actions", 2)
        check_range(actions, -np.ones(actions.shape[1]), np.ones(actions.shape[1]))
        pos, rot = self._eef_pose(obs)
        hand_q = self._hand_q(obs)
        lengths |= {"actions": len(actions), "obs/eef": len(pos), "obs/gripper_qpos": len(hand_q)}
        length = check_lengths(lengths)
        next_pose = None
        if "next_obs" in demo and isinstance(demo["next_obs"], h5py.Group):
            try:
                p, r = self._eef_pose(demo["next_obs"], prefix="next_obs")
                next_pose = (p[-1], r[-1])
            except EpisodeError:
                next_pose = None  # next_obs without poses: the last delta is zero, as without next_obs
        lo, hi = self._hand_slice(actions.shape[1])
        state = np.concatenate(
            [pos, Rotation.from_matrix(rot @ PALM_DOWN.T).as_rotvec(), hand_q], axis=1
        ).astype(np.float32)
        physical = np.zeros((length, 12), dtype=np.float32)
        poses_p = np.concatenate([pos, [next_pose[0] if next_pose else pos[-1]]])
        poses_r = np.concatenate([rot, [next_pose[1] if next_pose else rot[-1]]])
        physical[:, :3] = poses_p[1:] - poses_p[:-1]
        physical[:, 3:6] = Rotation.from_matrix(
            np.einsum("tij,tkj->tik", poses_r[1:], poses_r[:-1])
        ).as_rotvec()
        physical[:, 6:] = self.hand.normalized_to_joints(np.clip(actions[:, lo:hi], -1.0, 1.0))
        return {"state": state, "action": physical, "images": images, "length": length}

    def _eef_pose(self, obs: h5py.Group, prefix: str = "obs") -> tuple[np.ndarray, np.ndarray]:
        """Grip-site positions (T, 3) and rotation matrices (T, 3, 3) in the base frame."""
        arms = ["right_", ""]
        base_pos = _first_present(obs, [f"robot0_base_to_{a}eef_pos" for a in arms])
        base_quat = _first_present(obs, [f"robot0_base_to_{a}eef_quat_site" for a in arms])
        if base_pos and base_quat:
            pos = read_numeric(obs, base_pos, 2)
            rot = Rotation.from_quat(read_numeric(obs, base_quat, 2)).as_matrix()
            return pos, rot
        world_pos = _first_present(obs, [f"robot0_{a}eef_pos" for a in arms])
        world_quat = _first_present(
            obs, [f"robot0_{a}eef_quat_site" for a in arms] + [f"robot0_{a}eef_quat" for a in arms]
        )
        if not (world_pos and world_quat and "robot0_base_pos" in obs and "robot0_base_quat" in obs):
            raise EpisodeError(
                f"{prefix}/robot0_eef_pos",
                "needs robot0_base_to_eef_pos + _quat_site, or robot0_eef_pos + eef_quat(_site) with "
                f"robot0_base_pos + robot0_base_quat; stored: {sorted(obs)}",
            )
        t_base = read_numeric(obs, "robot0_base_pos", 2)
        r_base = Rotation.from_quat(read_numeric(obs, "robot0_base_quat", 2)).as_matrix()
        pos = np.einsum("tji,tj->ti", r_base, read_numeric(obs, world_pos, 2) - t_base)
        rot = np.einsum(
            "tji,tjk->tik", r_base, Rotation.from_quat(read_numeric(obs, world_quat, 2)).as_matrix()
        )
        return pos, rot

    def _hand_q(self, obs: h5py.Group) -> np.ndarray:
        key = _first_present(obs, ["robot0_right_gripper_qpos", "robot0_gripper_qpos"])
        if key is None:
            raise EpisodeError("obs/robot0_gripper_qpos", f"missing; stored: {sorted(obs)}")
        qpos = read_numeric(obs, key, 2)
        names = list(self.hand.mjcf_joint_names)
        if qpos.shape[1] == len(self.hand.joint_names):
            return qpos
        if qpos.shape[1] != len(names):
            raise EpisodeError(
                f"obs/{key}",
                f"{qpos.shape[1]} joints; hand {self.hand.name!r} has {len(names)} (6 actuated)",
            )
        return qpos[:, [names.index(j) for j in self.hand.joint_names]]

    def object_states(self, demo: h5py.Group, length: int, layout: str = "object") -> np.ndarray:
        """The stored `obs/object` (robosuite's `object-state` as robomimic records it), (T, n) float32."""
        if check_environment_state(layout) != "object":
            raise EpisodeError(
                "obs/object",
                f"environment_state={layout!r} is computed from simulator states; robomimic files store only "
                "robosuite's object-state (use environment_state='object')",
            )
        try:
            values = read_numeric(demo["obs"], "object", 2)
        except EpisodeError as err:
            raise EpisodeError("obs/object", f"{err.reason} (asked for with environment_state)") from err
        if len(values) != length:
            raise EpisodeError("obs/object", f"{len(values)} steps for {length} actions")
        return values.astype(np.float32)

    def object_state_names(self, demo: h5py.Group, layout: str = "object") -> list[str]:
        """`object_<index>`: robomimic does not record which observables `obs/object` concatenates."""
        values = self.object_states(demo, len(demo["actions"]), layout)
        return [f"object_{i}" for i in range(values.shape[1])]

    def frames(
        self, demo: h5py.Group, images: dict[str, str], length: int
    ) -> Iterator[dict[str, np.ndarray]]:
        """The stored images, one step at a time (never a whole episode in memory)."""
        dsets = {role: demo["obs"][key] for role, key in images.items()}
        for t in range(length):
            yield {role: np.ascontiguousarray(d[t]) for role, d in dsets.items()}


def keeps_simulator_states(path: str, demos: list[str]) -> bool:
    """Whether every demo of a robomimic file stores its MuJoCo `states` and `model_file`."""
    with h5py.File(path, "r") as f:
        return bool(demos) and all(
            "states" in f["data"][d] and "model_file" in f["data"][d].attrs for d in demos
        )


class RobomimicReplay:
    """A robomimic file with simulator states: kinematics, actions and environment state from replaying
    the states in the recording's env (`RobosuiteReplayer`, no rendering), images as stored."""

    actions_from = "commanded (the recorded states replayed with the recording's controller in robosuite)"

    def __init__(self, source: SourceFile, hand: str, cameras: dict[str, str]):
        """The hand input's place in `actions` comes from the recording's controller layout, so no
        `hand_action_slice` is needed (the stored reader only supplies the images)."""
        from lerobot_index.converters.robosuite_replay import RobosuiteReplayer

        self.stored = RobomimicReader(source, hand, cameras)
        self.replayer = RobosuiteReplayer(source, hand, cameras={}, image_size=0)

    def checked_arrays(self, demo: h5py.Group) -> tuple[np.ndarray, np.ndarray]:
        """(states, 12-D actions with the hand targets; EEF part zero until replayed), checked."""
        states, actions = self.replayer.read_demo(demo)
        _, lengths = self.stored.read_images(demo)
        check_lengths({**lengths, "states": len(states)})
        return states, np.concatenate([np.zeros((len(actions), 6)), self.replayer.hand_targets(actions)], 1)

    def episode(self, demo: h5py.Group, environment_state: str | None):
        """(observation.state, 12-D action, environment state or None, frame iterator)."""
        states, actions = self.replayer.read_demo(demo)
        images, lengths = self.stored.read_images(demo)
        length = check_lengths({**lengths, "states": len(states)})
        self.replayer.load(demo, states)
        obs_state, physical = self.replayer.kinematics(states, actions)
        env_state = self.replayer.object_states(states, environment_state) if environment_state else None
        return obs_state, physical, env_state, self.stored.frames(demo, images, length)

    def object_state_names(self, demo: h5py.Group, layout: str = "object") -> list[str]:
        return self.replayer.object_state_names(demo, layout)

    def close(self) -> None:
        self.replayer.close()
