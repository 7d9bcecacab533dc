"""Where a policy fails: each evaluated rollout's funnel outcome at its object's initial table position.

A closed-loop policy's failures can cluster in one region of the placement sampler's range: the demo's tiny
policy reaches 10 of the 12 Lift cubes placed at world x <= 1.5 cm but 2 of the 8 beyond (robosuite
samples x in ±3 cm), while the scripted expert succeeds from all 20 of those initial states.
The plot shows this per task; the returned counts are the numbers behind it.
"""

from __future__ import annotations

from pathlib import Path

from lerobot_index.analysis.funnel_report import load_episodes

OUTCOMES = ("task", "grasp", "reach", "none")
"""Deepest funnel event of a rollout, best first: success, a held grasp, a reach, nothing."""
COLORS = {"task": "tab:green", "grasp": "tab:orange", "reach": "tab:blue", "none": "tab:red"}


def outcome(funnel: dict) -> str:
    """The deepest funnel event a rollout achieved (the funnel flags are independent: a rollout can
    succeed without a logged reach, and it then counts as a success)."""
    if funnel.get("succeeded"):
        return "task"
    if funnel.get("grasped"):
        return "grasp"
    if funnel.get("reached"):
        return "reach"
    return "none"


def placement_outcomes(eval_dir: Path) -> dict[str, list[dict]]:
    """Per task: [{"seed", "x", "y", "outcome"}] from `eval_dir/episodes.json` (world-frame object
    position at reset, metres)."""
    result: dict[str, list[dict]] = {}
    for ep in load_episodes(eval_dir):
        x, y = ep["initial"]["object_pos"][:2]
        point = {"seed": ep["seed"], "x": x, "y": y, "outcome": outcome(ep["funnel"])}
        result.setdefault(ep["task"], []).append(point)
    return result


def plot_placement_outcomes(eval_dir: Path, path: Path) -> dict[str, dict[str, int]]:
    """Scatter of initial object positions coloured by outcome, one panel per task; returns the outcome
    counts per task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = placement_outcomes(eval_dir)
    fig, axes = plt.subplots(1, len(points), figsize=(3.6 * len(points) + 0.6, 3.6), squeeze=False)
    counts: dict[str, dict[str, int]] = {}
    for ax, (task, rows) in zip(axes[0], points.items(), strict=True):
        counts[task] = {name: sum(r["outcome"] == name for r in rows) for name in OUTCOMES}
        for name in OUTCOMES:
            xs = [100 * r["x"] for r in rows if r["outcome"] == name]
            ys = [100 * r["y"] for r in rows if r["outcome"] == name]
            ax.scatter(xs, ys, s=36, color=COLORS[name], label=f"{name} ({len(xs)})", edgecolors="k", lw=0.4)
        ax.set(xlabel="object x at reset (cm, world)", ylabel="object y (cm)", title=task, aspect="equal")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle("deepest funnel event per rollout, by initial object position", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return counts
