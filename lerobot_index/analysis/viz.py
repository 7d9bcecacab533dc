"""`lerobot-index viz`: a rerun recording of a dataset episode or of a policy rollout.

Both recordings share one entity layout, written by the same helpers, on the timelines `frame` (the dataset
frame / control step) and `time` (seconds):

- `cameras/<role>`: the camera images the policy sees (`global`, `wrist`);
- `eef/path`, `eef/position`: the measured EEF position (base frame, m), the path up to this frame;
- `hand/measured/<joint>`, `hand/commanded/<joint>`: measured joints and the action's joint targets (rad);
- `intent/gamma`, `intent/aperture_m`: γ and the virtual aperture of the commanded hand pose (the dataset's
  `index.gamma` / `index.aperture`), and `intent/measured/gamma`, `intent/measured/aperture_m` of the
  measured hand, with the dataset's (`meta/info.json`) or the checkpoint's γ calibration;
- `task`: the language instruction.

A rollout adds what only a rollout has: `intent/gamma_hat` (the policy's γ̂, the entry of the latest
predicted chunk that the step executes), `funnel/reach_distance_m`, `funnel/contacts`, `funnel/grasp` per
step, `funnel/events` (reach, grasp, grasp held, task success as text at their step) and `episode` (seed,
policy, funnel). Frame t of a rollout is control step t: the observation the policy acted on, its action,
and the step's outcome (contacts, funnel events), as a LeRobotDataset frame pairs observation and action.

Rollouts are recorded by `lerobot-index eval --max-recordings N` (the same rollout loop as every other
evaluation) and `lerobot-index viz --policy.path ...` (one seeded episode). Open a `.rrd` with
`rerun <file>` (the viewer ships with rerun-sdk).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lerobot_index.features import HAND_SLICE

if TYPE_CHECKING:
    from lerobot_index.intent import IntentBounds

logger = logging.getLogger(__name__)

ROLLOUT_ONLY_ENTITIES = (
    "intent/gamma_hat",
    "funnel/reach_distance_m",
    "funnel/contacts",
    "funnel/grasp",
    "funnel/events",
    "episode",
)
"""Entities of a rollout recording that a dataset recording has not (everything else is shared)."""
FUNNEL_EVENTS = (
    ("first_reach_step", "reach: grasp point within 3 cm of the object"),
    ("first_grasp_step", "grasp: first step of the contact run that became a secure hold"),
    ("first_grasp_held_step", "grasp held: 30 consecutive grasp steps"),
    ("first_success_step", "task success"),
)


@dataclass(frozen=True)
class HandIntent:
    """Virtual aperture and γ of hand joint vectors: the hand model's FK, one task's bounds, the aperture
    kind they are in — the computation behind the dataset's `index.gamma`."""

    hand: str
    bounds: IntentBounds
    aperture_kind: str = "unsigned"

    @classmethod
    def from_calibration(cls, calibration, task: str) -> HandIntent:
        """From an `IntentCalibration` (a dataset's, or a checkpoint's)."""
        return cls(calibration.hand, calibration.bounds_for(task), calibration.aperture)

    @classmethod
    def from_preprocessor(cls, preprocessor, task: str, hand: str) -> HandIntent:
        """The calibration a checkpoint trained with (its γ processor step), else the hand's references."""
        from lerobot_index.intent.processor import IntentProcessorStep

        for step in getattr(preprocessor, "steps", []):
            if isinstance(step, IntentProcessorStep):
                return cls(step.hand, step.bounds_for(task), step.aperture)
        from lerobot_index.processor_index import reference_calibration

        logger.info("the policy has no γ calibration: measured γ uses the %s hand's reference bounds", hand)
        return cls.from_calibration(reference_calibration(hand), task)

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., 6) joints (rad) -> (aperture (m), γ), each (...,)."""
        from lerobot_index.intent import get_hand_model

        d = get_hand_model(self.hand).aperture(np.asarray(q, dtype=np.float64), self.aperture_kind)
        return np.asarray(d), np.asarray(self.bounds.gamma(d))


def hand_joint_names(hand: str) -> list[str]:
    """Entity names of the 6 hand joints: the converter's `observation.state` names (`<joint>_rad`)."""
    from lerobot_index.converters.writer import state_names
    from lerobot_index.intent import get_hand_model

    return state_names(get_hand_model(hand))[HAND_SLICE]


def to_uint8_image(chw) -> np.ndarray:
    """A LeRobot image tensor (3, H, W) float in [0, 1] -> (H, W, 3) uint8."""
    array = np.asarray(chw, dtype=np.float32)
    return np.clip(np.rint(array.transpose(1, 2, 0) * 255), 0, 255).astype(np.uint8)


class EpisodeRecording:
    """One `.rrd` file written frame by frame in the shared layout (module docstring)."""

    def __init__(self, output: Path, recording_id: str, fps: float, joint_names: list[str], task: str):
        import rerun as rr

        self.rr = rr
        self.output = Path(output)
        self.fps = float(fps)
        self.joint_names = list(joint_names)
        self.path: list[np.ndarray] = []
        self.stream = rr.RecordingStream("lerobot_index", recording_id=recording_id)
        self.output.parent.mkdir(parents=True, exist_ok=True)
        self.stream.save(str(self.output))
        self.stream.log("task", rr.TextDocument(str(task)), static=True)

    def frame(
        self,
        index: int,
        images: dict[str, np.ndarray],
        state: np.ndarray,
        action: np.ndarray,
        scalars: dict[str, float],
        time_s: float | None = None,
    ) -> None:
        """Log frame `index`: images {role: (H, W, 3) uint8}, the 12-D state and action, named scalars."""
        rr, log = self.rr, self.stream.log
        self.stream.set_time("frame", sequence=int(index))
        self.stream.set_time("time", duration=float(index / self.fps if time_s is None else time_s))
        for role, image in images.items():
            log(f"cameras/{role}", rr.Image(image))
        state = np.asarray(state, dtype=np.float64)
        self.path.append(state[:3])
        log("eef/path", rr.LineStrips3D([np.asarray(self.path)]))
        log("eef/position", rr.Points3D([state[:3]], radii=0.005))
        for j, name in enumerate(self.joint_names):
            log(f"hand/measured/{name}", rr.Scalars(float(state[6 + j])))
            log(f"hand/commanded/{name}", rr.Scalars(float(action[6 + j])))
        for entity, value in scalars.items():
            if value is not None and np.isfinite(value):
                log(entity, rr.Scalars(float(value)))

    def text(self, entity: str, text: str, static: bool = False) -> None:
        if static:
            self.stream.log(entity, self.rr.TextDocument(text, media_type="text/markdown"), static=True)
        else:
            self.stream.log(entity, self.rr.TextLog(text))

    def close(self) -> Path:
        self.stream.flush()
        self.stream.disconnect()
        return self.output


def intent_scalars(
    prefix: str, aperture: np.ndarray | float | None, gamma: np.ndarray | float | None
) -> dict[str, float | None]:
    return {f"{prefix}/gamma": gamma, f"{prefix}/aperture_m": aperture}


def record_dataset_episode(repo_id: str, root: Path, episode: int, output: Path) -> Path:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_index.intent import IntentCalibration

    ds = LeRobotDataset(repo_id, root=root, episodes=[episode], video_backend="pyav")
    if ds.num_frames == 0:
        raise ValueError(
            f"{root}: episode {episode} has no frames (the dataset has {ds.meta.total_episodes})"
        )
    state_names = ds.meta.features["observation.state"]["names"] or [f"s{i}" for i in range(12)]
    task = str(ds[0]["task"])
    calibration = IntentCalibration.from_features(ds.meta.features, str(root))
    intent = HandIntent.from_calibration(calibration, task) if calibration else None
    recording = EpisodeRecording(
        output, f"{repo_id}/episode_{episode}", ds.fps, state_names[HAND_SLICE], task
    )
    for i in range(ds.num_frames):
        item = ds[i]
        state, action = item["observation.state"].numpy(), item["action"].numpy()
        scalars = {}
        for key, entity in (("index.gamma", "intent/gamma"), ("index.aperture", "intent/aperture_m")):
            if key in item:
                scalars[entity] = float(np.asarray(item[key]).reshape(-1)[0])
        if intent is not None:
            scalars.update(intent_scalars("intent/measured", *(float(x) for x in intent(state[HAND_SLICE]))))
        images = {key.rsplit(".", 1)[-1]: to_uint8_image(item[key]) for key in ds.meta.camera_keys}
        recording.frame(int(item["frame_index"]), images, state, action, scalars, float(item["timestamp"]))
    return recording.close()


def record_rollout(
    output: Path,
    episode: dict,
    images: dict[str, np.ndarray],
    states: np.ndarray,
    actions: np.ndarray,
    intent: HandIntent,
    fps: float,
    task: str,
    hand: str,
    policy: str = "",
) -> Path:
    """Write one rollout: `episode` is its `lerobot-index eval` record (steps, funnel, γ̂ chunks, seed),
    `images` {role: (T, H, W, 3) uint8}, `states` (T, 12) and `actions` (T, 12) what the policy saw and
    commanded at each of the T control steps."""
    from lerobot_index.analysis.contact_aligned import executed_gamma

    steps = episode["steps"]
    n = len(steps)
    if len(states) != n or len(actions) != n or any(len(v) != n for v in images.values()):
        raise ValueError(
            f"rollout of {n} steps but {len(states)} states, {len(actions)} actions, "
            f"{ {k: len(v) for k, v in images.items()} } images"
        )
    states, actions = np.asarray(states, dtype=np.float64), np.asarray(actions, dtype=np.float64)
    d_cmd, g_cmd = intent(actions[:, HAND_SLICE])
    d_meas, g_meas = intent(states[:, HAND_SLICE])
    chunks = episode.get("gamma_chunks") or []
    gamma_hat = executed_gamma(chunks, n) if chunks else np.full(n, np.nan)
    events: dict[int, list[str]] = {}
    for key, text in FUNNEL_EVENTS:
        step = episode.get("funnel", {}).get(key)
        if step is not None:
            events.setdefault(int(step), []).append(text)
    recording = EpisodeRecording(
        output,
        f"{episode.get('task', '')}/seed_{episode.get('seed')}/policy_seed_{episode.get('policy_seed')}",
        fps,
        hand_joint_names(hand),
        task,
    )
    summary = {k: episode.get(k) for k in ("task", "seed", "policy_seed", "episode", "funnel")}
    recording.text("episode", f"policy: `{policy}`\n\n```json\n{json.dumps(summary, indent=2)}\n```", True)
    for t in range(n):
        scalars = {
            **intent_scalars("intent", d_cmd[t], g_cmd[t]),
            **intent_scalars("intent/measured", d_meas[t], g_meas[t]),
            "intent/gamma_hat": gamma_hat[t],
            "funnel/reach_distance_m": steps[t]["reach_distance"],
            "funnel/contacts": steps[t]["contacts"],
            "funnel/grasp": float(bool(steps[t]["grasp"])),
        }
        recording.frame(t, {role: v[t] for role, v in images.items()}, states[t], actions[t], scalars)
        for text in events.get(t, []):
            recording.text("funnel/events", text)
    return recording.close()


def rollout_arrays(data: dict, n_steps: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """LeRobot `rollout(..., return_observations=True)` output of one env -> (images, states, actions) of
    the `n_steps` control steps (the observation after the last step is dropped, as in a dataset)."""
    obs = data["observation"]
    images = {
        key.rsplit(".", 1)[-1]: np.stack([to_uint8_image(x) for x in value[0, :n_steps].numpy()])
        for key, value in obs.items()
        if key.startswith("observation.images.")
    }
    return images, obs["observation.state"][0, :n_steps].numpy(), data["action"][0, :n_steps].numpy()
