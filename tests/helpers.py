"""Small LeRobotDatasets of the data contract, built inside tests (nothing is downloaded)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_index.intent import get_hand_model

TASKS = ("lift the red cube", "stack the red cube on the green cube")


def closing_hand_actions(hand_name: str, length: int, rng: np.random.Generator) -> np.ndarray:
    """Hand joint targets (rad) of a reach-then-close demo: open pre-shape, ramp to a grasp pose, hold."""
    hand = get_hand_model(hand_name)
    pre = np.array([-1, -1, -1, -1, -0.6, 1.0])
    grasp = np.array([0.05, 0.05, 0.05, 0.05, 0.1, 1.0]) + rng.normal(0, 0.02, 6)
    start, end = int(0.4 * length), int(0.7 * length)
    s = np.clip((np.arange(length) - start) / max(end - start, 1), 0, 1)[:, None]
    return hand.normalized_to_joints(pre + s * (grasp - pre))


def make_hand_dataset(
    root: Path,
    repo_id: str = "local/index_test",
    episodes: int = 3,
    length: int = 24,
    image_size: int = 32,
    fps: int = 30,
    policy_features: bool = False,
    camera_dtype: str = "video",
):
    """A LeRobotDataset with 12-D actions (6 EEF deltas + 6 FDH-6 joints), two tasks and one camera
    (`camera_dtype` "video", or "image": PNG frames inside the parquet files).

    `policy_features=True` adds what the robosuite_dex env gives a policy: the wrist camera and the 18-D
    `observation.hand_history` (the last 3 hand states, oldest first, edge-padded), with
    `observation.state[6:]` the hand state (the previous step's hand target)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    camera = {
        "dtype": camera_dtype,
        "shape": (image_size, image_size, 3),
        "names": ["height", "width", "channels"],
    }
    features = {
        "observation.images.global": camera,
        "observation.state": {"dtype": "float32", "shape": (12,), "names": [f"s{i}" for i in range(12)]},
        "action": {"dtype": "float32", "shape": (12,), "names": [f"a{i}" for i in range(12)]},
    }
    if policy_features:
        features["observation.images.wrist"] = camera
        features["observation.hand_history"] = {
            "dtype": "float32",
            "shape": (18,),
            "names": [f"q{t}_{i}" for t in (-2, -1, 0) for i in range(6)],
        }
    ds = LeRobotDataset.create(
        repo_id,
        fps=fps,
        features=features,
        root=root,
        robot_type="gr1_fdh6",
        use_videos=camera_dtype == "video",
        video_backend="pyav",
    )
    rng = np.random.default_rng(0)
    for ep in range(episodes):
        hand = closing_hand_actions("fdh6", length, rng)
        measured = np.concatenate([hand[:1], hand[:-1]])  # the hand reaches each target one step later
        for t in range(length):
            action = np.concatenate([rng.normal(0, 0.005, 6), hand[t]]).astype(np.float32)
            frame = {
                "observation.images.global": rng.integers(
                    0, 255, (image_size, image_size, 3), dtype=np.uint8
                ),
                "observation.state": rng.normal(0, 1, 12).astype(np.float32),
                "action": action,
                "task": TASKS[ep % 2],
            }
            if policy_features:
                frame["observation.state"][6:] = measured[t]
                frame["observation.images.wrist"] = rng.integers(
                    0, 255, (image_size, image_size, 3), dtype=np.uint8
                )
                history = measured[[max(t - 2, 0), max(t - 1, 0), t]]
                frame["observation.hand_history"] = history.reshape(18).astype(np.float32)
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()
    return ds


def make_act_checkpoint(directory: Path, image_size: int = 64) -> Path:
    """A freshly initialised (untrained) LeRobot ACT on the robosuite_dex env's features, saved like
    lerobot-train's `pretrained_model/`: the trivially constructed baseline the eval paths are tested with."""
    from lerobot.configs.types import FeatureType
    from lerobot.envs.utils import env_to_policy_features
    from lerobot.policies.act.configuration_act import ACTConfig
    from lerobot.policies.act.modeling_act import ACTPolicy
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_index.envs.configs import RobosuiteDexEnvConfig

    features = env_to_policy_features(RobosuiteDexEnvConfig(image_size=image_size))
    config = ACTConfig(
        device="cpu",
        chunk_size=8,
        n_action_steps=6,
        dim_model=64,
        dim_feedforward=128,
        n_heads=2,
        n_encoder_layers=1,
        n_decoder_layers=1,
        use_vae=False,
        pretrained_backbone_weights=None,  # ImageNet weights live on an unreachable host
        push_to_hub=False,
    )
    # cameras and proprioception only: the task-sized environment state would tie it to the task it was
    # built for (the eval tests run it on Lift and Stack)
    config.input_features = {
        k: f for k, f in features.items() if f.type not in (FeatureType.ACTION, FeatureType.ENV)
    }
    config.output_features = {k: f for k, f in features.items() if f.type is FeatureType.ACTION}
    policy = ACTPolicy(config)
    pre, post = make_pre_post_processors(config, dataset_stats=None)
    policy.save_pretrained(directory)
    pre.save_pretrained(directory)
    post.save_pretrained(directory)
    return directory


def _rrd_chunks(path: Path) -> list:
    from rerun.chunk import RrdReader

    return RrdReader(path).stream().to_chunks()


def rrd_columns(path: Path, entity: str, column: str) -> dict[int, list]:
    """{frame: values} of one component column (e.g. "Scalars:scalars") of `entity` in a `.rrd` file."""
    out: dict[int, list] = {}
    for chunk in _rrd_chunks(path):
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        if column not in batch.schema.names:
            continue
        frames = batch.column("frame").to_pylist() if "frame" in batch.schema.names else [-1] * batch.num_rows
        for frame, value in zip(frames, batch.column(column).to_pylist(), strict=True):
            if value is not None:
                out.setdefault(frame, []).extend(value)
    return dict(sorted(out.items()))


def rrd_entities(path: Path) -> set[str]:
    """Entities of a `.rrd` file that hold component data (rerun's own properties left out)."""
    return {c.entity_path for c in _rrd_chunks(path) if not c.is_empty} - {"/__properties"}


def synthetic_rollout(n: int = 6, image_size: int = 8, **funnel) -> dict:
    """Arguments of `record_rollout` for an n-step FDH-6 rollout that never touched a simulator: a hand
    closing from the open pre-shape, first funnel events from `funnel` (e.g. first_reach_step=2)."""
    from lerobot_index.analysis.viz import HandIntent
    from lerobot_index.intent import IntentBounds

    rng = np.random.default_rng(0)
    hand = closing_hand_actions("fdh6", n + 1, rng)
    states = np.concatenate([rng.normal(0, 0.1, (n, 6)), hand[:-1]], axis=1)
    actions = np.concatenate([rng.normal(0, 0.01, (n, 6)), hand[1:]], axis=1)
    events = {k: None for k in ("first_reach_step", "first_grasp_step", "first_grasp_held_step")}
    steps = [
        {"step": t, "reach_distance": 0.1 - 0.01 * t, "contacts": t // 2, "grasp": t > n // 2}
        for t in range(n)
    ]
    episode = {
        "task": "Lift",
        "seed": 7,
        "policy_seed": 7,
        "episode": 0,
        "funnel": {**events, "first_success_step": None, **funnel},
        "steps": steps,
        "gamma_chunks": [{"step": 0, "gamma_hat": list(np.linspace(0, 1, n))}],
    }
    images = {
        role: rng.integers(0, 255, (n, image_size, image_size, 3), dtype=np.uint8)
        for role in ("global", "wrist")
    }
    return {
        "episode": episode,
        "images": images,
        "states": states,
        "actions": actions,
        "intent": HandIntent("fdh6", IntentBounds(d_min=-0.06, d_max=0.05), "signed"),
        "fps": 30,
        "task": "lift the red cube",
        "hand": "fdh6",
    }
