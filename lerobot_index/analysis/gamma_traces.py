"""γ̂ over time for every rollout of an eval folder, with each rollout's first contact and grasp marked."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_index.analysis.contact_aligned import executed_gamma


def plot_gamma_traces(eval_dir: Path, path: Path, max_rollouts: int = 20) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes = json.loads((Path(eval_dir) / "episodes.json").read_text())[:max_rollouts]
    fig, ax = plt.subplots(figsize=(7, 3.4))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, ep in enumerate(episodes):
        color = colors[i % len(colors)]
        gamma = executed_gamma(ep.get("gamma_chunks", []), len(ep["steps"]))
        ax.plot(gamma, color=color, lw=1, alpha=0.8)
        contact = next((s["step"] for s in ep["steps"] if s["contacts"] > 0), None)
        if contact is not None and np.isfinite(gamma[contact]):
            ax.plot(contact, gamma[contact], "o", color=color, ms=4)
        held = ep["funnel"].get("first_grasp_held_step")
        if held is not None and held < len(gamma) and np.isfinite(gamma[held]):
            ax.plot(held, gamma[held], "s", color=color, ms=4)
    ax.set(xlabel="control step", ylabel="γ̂ (executed)", ylim=(-0.05, 1.05))
    ax.set_title(f"{len(episodes)} rollouts; ● first contact, ■ grasp held 30 steps", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
