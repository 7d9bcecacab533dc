"""Dexterous hand models: actuated joints, joint coupling, batched fingertip FK and the virtual aperture.

A hand is described by a `HandSpec` (plain data, one registry entry per hand) and turned into a `HandModel`,
which reads the hand's MJCF for the kinematics and the actuator ranges (a kinematics-only copy of
robosuite's, shipped in `mjcf/`, so γ needs no robosuite installed). Nothing here imports robosuite, so
this module stays cheap to import.

Conventions (the data contract, design §3):
- `q` is the hand part of the action, `action[..., 6:12]`: the 6 *actuated* joint angles in radians, in the
  order of `HandSpec.joint_names` (robosuite's hand action order: pinky, ring, middle, index, thumb bend,
  thumb rotation).
- robosuite drives every MJCF joint with its own position actuator; one action dimension drives several
  actuators (`format_action` index copying), each mapped linearly onto its own ctrlrange. `full_qpos`
  reproduces exactly that, so coupled joints follow their actuated joint as in the simulator.
- Fingertips are points fixed in each finger's last link (robosuite's hand MJCFs have no tip sites): the
  collision-mesh vertex farthest from the link origin, as an offset in that link's frame.
- Positions are in metres in the hand root frame (the MJCF world frame, i.e. the gripper mount).
"""

from __future__ import annotations

import importlib.util
import re
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import torch

from lerobot_index.intent.tensors import ArrayLike, check_last_dim, from_torch, to_torch

FINGER_ORDER = ("thumb", "index", "middle", "ring", "pinky")
FK_CHUNK = 2048
APERTURE_KINDS = ("unsigned", "signed")


@dataclass(frozen=True)
class HandSpec:
    """One dexterous hand, as data. Adding a hand to the project is adding one of these to `HAND_SPECS`."""

    name: str
    """Registry id used in configs and CLIs ("fdh6")."""
    robosuite_gripper: str
    """robosuite gripper class that simulates this hand ("FourierRightHand")."""
    mjcf_file: str
    """MJCF file name in robosuite's `models/assets/grippers/`."""
    joint_names: tuple[str, ...]
    """The 6 actuated joints, in the order of action[6:12] (robosuite's hand action order)."""
    actuator_action_dims: tuple[int, ...]
    """For each MJCF actuator (file order), the hand action dimension that drives it: robosuite's
    `format_action` index copying, e.g. FourierRightHand's [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5]."""
    fingertip_frames: tuple[str, ...]
    """MJCF bodies carrying the fingertips: thumb, index, middle, ring, pinky."""
    fingertip_offsets: tuple[tuple[float, float, float], ...]
    """Each fingertip in its body's frame (m): the farthest collision-mesh vertex from the body origin."""
    description: str = ""


HAND_SPECS: dict[str, HandSpec] = {
    spec.name: spec
    for spec in (
        HandSpec(
            name="fdh6",
            robosuite_gripper="FourierRightHand",
            mjcf_file="fourier_right_hand.xml",
            joint_names=(
                "R_pinky_proximal_joint",
                "R_ring_proximal_joint",
                "R_middle_proximal_joint",
                "R_index_proximal_joint",
                "R_thumb_proximal_pitch_joint",
                "R_thumb_proximal_yaw_joint",
            ),
            actuator_action_dims=(0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5),
            fingertip_frames=(
                "R_thumb_distal_link",
                "R_index_intermediate_link",
                "R_middle_intermediate_link",
                "R_ring_intermediate_link",
                "R_pinky_intermediate_link",
            ),
            fingertip_offsets=(
                (0.03676, -0.00287, 0.0),
                (0.04357, -0.00138, -0.00001),
                (0.05175, 0.00152, -0.00001),
                (0.04357, -0.00139, -0.00001),
                (0.03723, -0.00389, -0.00001),
            ),
            description="Fourier FDH-6 right hand (GR-1), 11 joints, 6 actuated.",
        ),
        HandSpec(
            name="inspire",
            robosuite_gripper="InspireRightHand",
            mjcf_file="inspire_right_hand.xml",
            joint_names=(
                "joint_r_pinky_proximal",
                "joint_r_ring_proximal",
                "joint_r_middle_proximal",
                "joint_r_index_proximal",
                "joint_r_thumb_proximal_2",
                "joint_r_thumb_proximal_1",
            ),
            actuator_action_dims=(0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4, 5),
            fingertip_frames=(
                "r_thumb_distal",
                "r_index_distal",
                "r_middle_distal",
                "r_ring_distal",
                "r_pinky_distal",
            ),
            fingertip_offsets=(
                (0.02155, 0.01220, -0.00821),
                (-0.00091, 0.04519, -0.00603),
                (-0.00107, 0.04864, -0.00588),
                (-0.00044, 0.04520, -0.00603),
                (0.00005, 0.03733, -0.00675),
            ),
            description="Inspire RH56 right hand, 12 joints, 6 actuated.",
        ),
    )
}


KINEMATIC_MJCF_DIR = Path(__file__).with_name("mjcf")
"""The hands' kinematics-only MJCFs shipped with the package (`kinematic_mjcf` of robosuite 1.5.2's files,
MIT-licensed): γ needs no robosuite."""


def kinematic_mjcf(xml: str) -> str:
    """A hand MJCF with its meshes replaced by small spheres: the same bodies, joints, actuators and
    frames, so the same forward kinematics, compiling without mesh files. The fingertips are fixed
    offsets in each finger's last link (`HandSpec.fingertip_offsets`, measured on the meshes)."""
    root = ET.fromstring(xml)
    for asset in root.iter("asset"):
        for mesh in list(asset.iter("mesh")):
            asset.remove(mesh)
    for geom in root.iter("geom"):
        if geom.attrib.pop("mesh", None) is not None:
            geom.set("type", "sphere")
            geom.set("size", "0.002")
    header = "<!-- Kinematics-only copy of robosuite 1.5.2's hand MJCF (MIT): meshes -> spheres. -->\n"
    return header + ET.tostring(root, encoding="unicode") + "\n"


def robosuite_grippers_dir() -> Path:
    """robosuite's gripper asset folder, found without importing robosuite (its import is slow and noisy)."""
    spec = importlib.util.find_spec("robosuite")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError("robosuite is not installed; the hand MJCFs come from its assets")
    return Path(next(iter(spec.submodule_search_locations))) / "models" / "assets" / "grippers"


@dataclass(frozen=True)
class _Actuator:
    joint: str
    ctrl_low: float
    ctrl_high: float


class HandModel:
    """Kinematics of one hand: coupling, fingertip FK (pytorch-kinematics, batched) and the virtual aperture.

    All array methods take torch tensors or numpy arrays of any leading shape and return the same kind.
    """

    def __init__(self, spec: HandSpec, mjcf_dir: Path | None = None):
        self.spec = spec
        self.mjcf_path = (mjcf_dir or KINEMATIC_MJCF_DIR) / spec.mjcf_file
        if not self.mjcf_path.is_file():
            raise FileNotFoundError(f"hand '{spec.name}': MJCF not found at {self.mjcf_path}")
        self._chains: dict[tuple[torch.dtype, torch.device], object] = {}
        self._chain_lock = threading.Lock()

    # ---- static description -------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.spec.joint_names

    @property
    def fingertip_frames(self) -> tuple[str, ...]:
        return self.spec.fingertip_frames

    @property
    def fingertip_offsets(self) -> np.ndarray:
        return np.asarray(self.spec.fingertip_offsets, dtype=np.float64)

    @cached_property
    def mjcf_xml(self) -> str:
        """The MJCF text with `meshdir` made absolute, so it compiles from any working directory."""
        xml = self.mjcf_path.read_text()
        return re.sub(
            r'meshdir="([^"]*)"',
            lambda m: f'meshdir="{(self.mjcf_path.parent / m.group(1)).resolve()}/"',
            xml,
        )

    @cached_property
    def _actuators(self) -> tuple[_Actuator, ...]:
        root = ET.fromstring(self.mjcf_xml)
        acts = []
        for el in root.iter("actuator"):
            for act in el:
                low, high = (float(v) for v in act.attrib["ctrlrange"].split())
                acts.append(_Actuator(act.attrib["joint"], low, high))
        if len(acts) != len(self.spec.actuator_action_dims):
            raise ValueError(
                f"hand '{self.name}': {self.mjcf_path} has {len(acts)} actuators but the spec maps "
                f"{len(self.spec.actuator_action_dims)}"
            )
        return tuple(acts)

    @cached_property
    def mjcf_joint_names(self) -> tuple[str, ...]:
        """All hand joints, in MJCF order (the order of `full_qpos`)."""
        root = ET.fromstring(self.mjcf_xml)
        return tuple(j.attrib["name"] for j in root.find("worldbody").iter("joint"))

    @cached_property
    def _coupling(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per MJCF joint: (driving action dim, target at action -1, target at action +1)."""
        by_joint = {
            a.joint: (dim, a) for a, dim in zip(self._actuators, self.spec.actuator_action_dims, strict=True)
        }
        missing = [j for j in self.mjcf_joint_names if j not in by_joint]
        if missing:
            raise ValueError(f"hand '{self.name}': joints without an actuator: {missing}")
        dims = np.array([by_joint[j][0] for j in self.mjcf_joint_names])
        low = np.array([by_joint[j][1].ctrl_low for j in self.mjcf_joint_names])
        high = np.array([by_joint[j][1].ctrl_high for j in self.mjcf_joint_names])
        return dims, low, high

    @cached_property
    def joint_limits(self) -> np.ndarray:
        """(6, 2) radians: the actuated joints' command range (their actuators' ctrlrange)."""
        _, low, high = self._coupling
        index = [self.mjcf_joint_names.index(j) for j in self.joint_names]
        return np.stack([low[index], high[index]], axis=-1)

    # ---- joint-space maps -----------------------------------------------------------------------------
    def _check_q(self, q: ArrayLike, what: str = "hand joint angles") -> None:
        check_last_dim(q, 6, f"{what} for hand '{self.name}' (order {list(self.joint_names)})")

    def normalized_to_joints(self, a: ArrayLike) -> ArrayLike:
        """robosuite's hand action in [-1, 1] (clipped, as its gripper controller does) -> 6 targets (rad)."""
        self._check_q(a, "normalized hand action")
        t, kind = to_torch(a)
        low, high = (torch.as_tensor(x, dtype=t.dtype, device=t.device) for x in self.joint_limits.T)
        s = (t.clamp(-1.0, 1.0) + 1.0) / 2.0
        return from_torch(low + s * (high - low), kind)

    def joints_to_normalized(self, q: ArrayLike) -> ArrayLike:
        """6 joint targets (rad) -> robosuite's hand action in [-1, 1] (not clipped: callers decide)."""
        self._check_q(q)
        t, kind = to_torch(q)
        low, high = (torch.as_tensor(x, dtype=t.dtype, device=t.device) for x in self.joint_limits.T)
        return from_torch(2.0 * (t - low) / (high - low) - 1.0, kind)

    def full_qpos(self, q: ArrayLike) -> ArrayLike:
        """(..., 6) actuated joints -> (..., n_joints) all hand joints, MJCF order, coupled ones included.

        Each MJCF joint's target is its actuator's ctrlrange mapped by the driving action dimension, as
        robosuite's gripper controller does; commands outside the range are clipped, as the actuator does.
        """
        self._check_q(q)
        t, kind = to_torch(q)
        dims, low, high = self._coupling
        lim = torch.as_tensor(self.joint_limits, dtype=t.dtype, device=t.device)
        s = ((t - lim[:, 0]) / (lim[:, 1] - lim[:, 0])).clamp(0.0, 1.0)
        low_t, high_t = (torch.as_tensor(x, dtype=t.dtype, device=t.device) for x in (low, high))
        return from_torch(low_t + s[..., torch.as_tensor(dims, device=t.device)] * (high_t - low_t), kind)

    # ---- kinematics -------------------------------------------------------------------------------------
    def _chain(self, dtype: torch.dtype, device: torch.device):
        key = (dtype, device)
        with self._chain_lock:
            if key not in self._chains:
                import pytorch_kinematics as pk  # deferred: pulls in mujoco and scipy

                chain = pk.build_chain_from_mjcf(self.mjcf_xml).to(dtype=dtype, device=device)
                order = chain.get_joint_parameter_names()
                if tuple(order) != self.mjcf_joint_names:
                    raise RuntimeError(f"hand '{self.name}': chain joint order {order} != MJCF order")
                frame_index = chain.get_frame_indices(*self.fingertip_frames)
                self._chains[key] = (chain, frame_index)
            return self._chains[key]

    def fingertips_from_full_qpos(self, qpos: ArrayLike) -> ArrayLike:
        """(..., n_joints) MJCF joint angles -> (..., 5, 3) fingertip positions (m), hand root frame."""
        n = len(self.mjcf_joint_names)
        check_last_dim(qpos, n, f"MJCF joint angles for hand '{self.name}'")
        t, kind = to_torch(qpos)
        chain, frame_index = self._chain(t.dtype, t.device)
        offsets = torch.as_tensor(self.fingertip_offsets, dtype=t.dtype, device=t.device)
        tips = []
        # pytorch-kinematics materialises a 4x4 per frame and sample: chunks keep that in cache.
        for flat in t.reshape(-1, n).split(FK_CHUNK):
            frames = chain.forward_kinematics(flat, frame_indices=frame_index)
            mats = torch.stack([frames[f].get_matrix() for f in self.fingertip_frames], dim=1)  # (N, 5, 4, 4)
            tips.append(torch.einsum("nfij,fj->nfi", mats[..., :3, :3], offsets) + mats[..., :3, 3])
        tips = torch.cat(tips) if tips else t.new_zeros(0, 5, 3)
        return from_torch(tips.reshape(*t.shape[:-1], 5, 3), kind)

    def fingertips(self, q: ArrayLike) -> ArrayLike:
        """(..., 6) actuated joint angles -> (..., 5, 3) fingertips (m): thumb, index, middle, ring, pinky."""
        return self.fingertips_from_full_qpos(self.full_qpos(q))

    def aperture(self, q: ArrayLike, kind: str = "unsigned") -> ArrayLike:
        """(..., 6) -> (...,) virtual aperture (m).

        kind "unsigned": the paper's d_v = ||p_thumb - mean(index, middle, ring, pinky)||.
        kind "signed": (mean fingertip - thumb tip) projected on the open hand's thumb-to-fingers axis. It
        equals d_v in direction but keeps falling, through zero and below, as the fingers curl past the
        thumb, where d_v turns and grows again; see `signed_aperture`.
        """
        if kind == "unsigned":
            return aperture_from_fingertips(self.fingertips(q))
        if kind == "signed":
            return self.signed_aperture(q)
        raise ValueError(f"aperture kind must be one of {APERTURE_KINDS}; got {kind!r}")

    @cached_property
    def opening_axis(self) -> np.ndarray:
        """Unit vector from the thumb tip to the mean fingertip of the open reference pose (hand root frame):
        fingers and thumb bend at their lower limits, thumb rotation at its upper limit (opposed)."""
        open_q = self.normalized_to_joints(np.array([-1.0, -1.0, -1.0, -1.0, -1.0, 1.0]))
        tips = self.fingertips(open_q)
        axis = tips[1:].mean(axis=0) - tips[0]
        return axis / np.linalg.norm(axis)

    def signed_aperture(self, q: ArrayLike) -> ArrayLike:
        """(..., 6) -> (...,) signed aperture (m): (mean fingertip - thumb tip) . `opening_axis`.

        Monotone in closure where d_v is not: for the FDH-6 with the thumb bent under the palm, d_v stays
        at 61-67 mm while the fingers close from open to 0.7 (robosuite scale), the signed aperture falls
        from +51 to -62 mm. Negative values mean the fingertips have curled past the thumb tip.
        """
        tips = self.fingertips(q)
        t, kind = to_torch(tips)
        axis = torch.as_tensor(self.opening_axis, dtype=t.dtype, device=t.device)
        return from_torch((t[..., 1:, :].mean(dim=-2) - t[..., 0, :]) @ axis, kind)

    def __repr__(self) -> str:
        return f"HandModel({self.name!r}, mjcf={self.mjcf_path.name}, joints={list(self.joint_names)})"


def aperture_from_fingertips(tips: ArrayLike) -> ArrayLike:
    """(..., 5, 3) fingertips (thumb first) -> (...,) virtual aperture (m)."""
    t, kind = to_torch(tips)
    if t.shape[-2:] != (5, 3):
        raise ValueError(f"fingertips must have shape (..., 5, 3), thumb first; got {tuple(t.shape)}")
    return from_torch(torch.linalg.vector_norm(t[..., 0, :] - t[..., 1:, :].mean(dim=-2), dim=-1), kind)


_MODELS: dict[str, HandModel] = {}
_MODELS_LOCK = threading.Lock()


def list_hand_models() -> list[str]:
    return sorted(HAND_SPECS)


def get_hand_model(name: str) -> HandModel:
    """The (cached) `HandModel` registered as `name`; ValueError listing the known hands otherwise."""
    if name not in HAND_SPECS:
        raise ValueError(f"unknown hand model {name!r}; known hand models: {', '.join(list_hand_models())}")
    with _MODELS_LOCK:
        if name not in _MODELS:
            _MODELS[name] = HandModel(HAND_SPECS[name])
        return _MODELS[name]
