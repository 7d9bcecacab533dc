"""The dataset card: LeRobot's own card template, with a section saying how the dataset was made."""

from __future__ import annotations

from pathlib import Path

ENVIRONMENT_STATE_TEXT = {
    "object": "; `observation.environment_state` = robosuite's `object-state` observable (the task objects' "
    "world poses and their offsets to each gripper), recomputed from each recorded state.",
    "task": "; `observation.environment_state` = the task-agnostic state (object position, quaternion xyzw, "
    "reach vector from the palm's grip site, goal position, object-to-goal; base frame, m), recomputed "
    "from each recorded state.",
}
"""Card text per `--environment-state` layout."""


def provenance_markdown(report: dict, calibration: dict | None = None) -> str:
    lines = [
        "Converted by `lerobot-index convert` (`lerobot_policy_index`, the InDex "
        "LeRobot plugin) from robosuite / robomimic HDF5 demonstrations.",
        "",
        "**Sources**",
        "",
        "| file | format | sha256 |",
        "|---|---|---|",
    ]
    lines += [f"| `{Path(i['path']).name}` | {i['kind']} | `{i['sha256']}` |" for i in report["inputs"]]
    lines += [
        "",
        f"**Episodes**: {len(report['converted'])} converted, {len(report['skipped'])} skipped "
        f"(see `meta/index_conversion_report.json`); {report['frames']} frames at {report['fps']} fps.",
        "",
        "**Versions**: " + ", ".join(f"{k} {v}" for k, v in report["versions"].items()),
        "",
        "**Features** (InDex data contract): `action` = [EEF Δposition (m), Δaxis-angle (rad) in the base "
        "frame `robot0_base`, 6 hand joint targets (rad)]; `observation.state` = [EEF position, rotation "
        "vector relative to palm-down, 6 measured hand joints]; `observation.hand_history` = the last 3 hand "
        "joint states; `index.gamma` / `index.aperture` = grasp intent γ and the virtual aperture of the "
        "commanded hand pose (not policy features)"
        + (ENVIRONMENT_STATE_TEXT.get(report.get("options", {}).get("environment_state"), ".")),
    ]
    if calibration:
        bounds = ", ".join(
            f"{task}: [{b['d_min']:.4f}, {b['d_max']:.4f}] m" for task, b in calibration["bounds"].items()
        )
        lines += [
            "",
            "**γ calibration** (`meta/info.json`, with the `index.gamma` feature): "
            f"hand `{calibration['hand']}`, embodiment "
            f"`{calibration['embodiment']}`, {calibration['aperture']} aperture, {calibration['method']}; "
            f"bounds {bounds}.",
        ]
    return "\n".join(lines)


def write_card(root: Path, repo_id: str, report: dict, calibration: dict | None = None) -> Path:
    """README.md at the dataset root (what the Hub shows), from LeRobot's card template."""
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
    from lerobot.datasets.utils import create_lerobot_dataset_card

    meta = LeRobotDatasetMetadata(repo_id, root=root)
    card = create_lerobot_dataset_card(
        tags=["lerobot_index", "InDex", "dexterous"],
        dataset_info=meta.info,
        license="apache-2.0",
        repo_id=repo_id,
        dataset_description=provenance_markdown(report, calibration),
    )
    path = root / "README.md"
    card.save(str(path))
    return path
