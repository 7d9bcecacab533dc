"""`lerobot-index trajectories`: N stochastic rollouts from one nominal initial state.

Every rollout starts from the same env seed (same object placement and robot state); only the policy's
sampling noise differs. Plots: (left) the EEF paths in 3-D, translucent, one highlighted; (right) γ̂ against
time with each rollout's phases from its funnel events — approach (until the first hand–object contact),
grasp (contact until the grasp has been held 30 steps) and manipulation (after).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_index.analysis.contact_aligned import executed_gamma
from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy
from lerobot_index.envs.tasks import EVAL_SEED

PHASES = ("approach", "grasp", "manipulation")


def phases(episode: dict) -> np.ndarray:
    """Phase index (0 approach, 1 grasp, 2 manipulation) of every step of a rollout."""
    n = len(episode["steps"])
    contact = next((s["step"] for s in episode["steps"] if s["contacts"] > 0), n)
    held = episode["funnel"].get("first_grasp_held_step")
    held = n if held is None else held
    t = np.arange(n)
    return np.where(t < contact, 0, np.where(t < held, 1, 2))


def plot(episodes: list[dict], path: Path, highlight: int = 0) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 4.2))
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    axg = fig.add_subplot(1, 2, 2)
    colors = {0: "tab:blue", 1: "tab:orange", 2: "tab:green"}
    for i, ep in enumerate(episodes):
        path_xyz = np.array([s["eef_pos"] for s in ep["steps"]])
        main = i == highlight
        ax3d.plot(
            *path_xyz.T, color="k" if main else "tab:blue", alpha=1.0 if main else 0.18, lw=1.6 if main else 1
        )
        gamma = executed_gamma(ep.get("gamma_chunks", []), len(ep["steps"]))
        phase = phases(ep)
        for k in range(3):
            masked = np.where(phase == k, gamma, np.nan)
            axg.plot(masked, color=colors[k], alpha=1.0 if main else 0.25, lw=1.8 if main else 0.8)
    ax3d.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title=f"EEF paths, {len(episodes)} rollouts")
    for k, name in enumerate(PHASES):
        axg.plot([], [], color=colors[k], label=name)
    axg.set(xlabel="control step", ylabel="γ̂ (executed)", ylim=(-0.05, 1.05), title="γ̂ by phase")
    axg.legend(fontsize=8)
    axg.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def trajectories(
    policy_path: Path,
    output_dir: Path,
    task: str = "Lift",
    n_rollouts: int = 50,
    seed: int = EVAL_SEED,
    episode_length: int | None = None,
) -> dict:
    output_dir = Path(output_dir)
    if not (output_dir / "episodes.json").is_file():
        evaluate_policy(
            EvalSettings(
                policy_path=Path(policy_path),
                output_dir=output_dir,
                tasks=[task],
                n_episodes=n_rollouts,
                seed=seed,
                max_videos=1,
                episode_length=episode_length,
                same_initial_state=True,
            )
        )
    episodes = json.loads((output_dir / "episodes.json").read_text())
    plot(episodes, output_dir / "trajectories.png")
    return {"rollouts": len(episodes), "initial": episodes[0]["initial"] if episodes else None}
