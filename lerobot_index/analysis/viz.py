"""`lerobot-index viz`: a rerun recording of a dataset episode — both cameras, the EEF path in 3-D, the hand
joints, γ and the aperture on one timeline (`frame`, with the episode's timestamps as `time`).

Open the written `.rrd` with `rerun <file>` (the viewer ships with rerun-sdk).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def record_dataset_episode(repo_id: str, root: Path, episode: int, output: Path) -> Path:
    import rerun as rr
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(repo_id, root=root, episodes=[episode], video_backend="pyav")
    if ds.num_frames == 0:
        raise ValueError(
            f"{root}: episode {episode} has no frames (the dataset has {ds.meta.total_episodes})"
        )
    state_names = ds.meta.features["observation.state"]["names"] or [f"s{i}" for i in range(12)]
    rr.init("lerobot_index", recording_id=f"{repo_id}/episode_{episode}")
    output.parent.mkdir(parents=True, exist_ok=True)
    rr.save(str(output))
    path: list[np.ndarray] = []
    for i in range(ds.num_frames):
        item = ds[i]
        rr.set_time("frame", sequence=int(item["frame_index"]))
        rr.set_time("time", duration=float(item["timestamp"]))
        for key in ds.meta.camera_keys:
            image = (item[key].permute(1, 2, 0).numpy() * 255).astype(np.uint8)
            rr.log(f"cameras/{key.rsplit('.', 1)[-1]}", rr.Image(image))
        state = item["observation.state"].numpy()
        path.append(state[:3])
        rr.log("eef/path", rr.LineStrips3D([np.asarray(path)]))
        rr.log("eef/position", rr.Points3D([state[:3]], radii=0.005))
        for j, name in enumerate(state_names[6:12]):
            rr.log(f"hand/measured/{name}", rr.Scalars(float(state[6 + j])))
            rr.log(f"hand/commanded/{name}", rr.Scalars(float(item["action"][6 + j])))
        for key, entity in (("index.gamma", "intent/gamma"), ("index.aperture", "intent/aperture_m")):
            if key in item:
                rr.log(entity, rr.Scalars(float(np.asarray(item[key]).reshape(-1)[0])))
    rr.log("task", rr.TextDocument(str(ds[0]["task"])), static=True)
    rr.disconnect()
    return output
