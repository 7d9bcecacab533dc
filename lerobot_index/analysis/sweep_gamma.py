"""`lerobot-index sweep-gamma`: the paper's timing intervention on γ̂.

The same checkpoint is evaluated once per offset with InDex's `gamma_shift` (control steps; negative
advances γ̂, positive delays it; the EEF prediction is untouched). Every offset runs the same episodes:
episode i of a task is seeded `seed + i` for all offsets, so object placements and initial states are
identical and only the timing of γ̂ differs. Each offset's full eval record is kept (`shift_<k>/`), finished
offsets are skipped on a rerun, and success vs offset per task goes to `sweep.json` and `sweep.png`.
"""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy
from lerobot_index.envs.tasks import EVAL_SEED

OFFSETS = tuple(range(-12, 13, 3))


def offset_dir(output_dir: Path, offset: int) -> Path:
    return Path(output_dir) / f"shift_{offset:+d}"


def sweep_gamma(
    policy_path: Path,
    output_dir: Path,
    tasks: list[str],
    n_episodes: int = 50,
    offsets: tuple[int, ...] = OFFSETS,
    seed: int = EVAL_SEED,
    episode_length: int | None = None,
    max_videos: int = 0,
    hand: str = "fdh6",
    workers: int = 1,
    device: str | None = None,
) -> dict:
    output_dir = Path(output_dir)
    results: dict = {"offsets": list(offsets), "tasks": {t: {} for t in tasks}, "seeds": None}
    for offset in offsets:
        folder = offset_dir(output_dir, offset)
        if not (folder / "funnel.json").is_file():
            evaluate_policy(
                EvalSettings(
                    policy_path=Path(policy_path),
                    output_dir=folder,
                    tasks=tasks,
                    n_episodes=n_episodes,
                    seed=seed,
                    max_videos=max_videos,
                    episode_length=episode_length,
                    hand=hand,
                    workers=workers,
                    device=device,
                    policy_overrides={"gamma_shift": offset},
                )
            )
        summary = json.loads((folder / "funnel.json").read_text())
        if results["seeds"] is None:
            results["seeds"] = summary["seeds"]
        elif summary["seeds"] != results["seeds"]:
            raise RuntimeError(
                f"{folder}: evaluated on other seeds than the other offsets; delete it and rerun"
            )
        for task in tasks:
            results["tasks"][task][str(offset)] = summary["per_task"][task]
    output_dir.mkdir(parents=True, exist_ok=True)
    (output_dir / "sweep.json").write_text(json.dumps(results, indent=2) + "\n")
    plot(results, output_dir / "sweep.png")
    return results


def plot(results: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    offsets = results["offsets"]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for task, by_offset in results["tasks"].items():
        rates = [100 * (by_offset[str(k)]["SR_task"] or 0.0) for k in offsets]
        n = by_offset[str(offsets[0])]["counts"]["episodes"]
        ax.plot(offsets, rates, marker="o", label=f"{task} (n={n} per offset)")
    ax.axvline(0, color="k", lw=0.6)
    ax.set(
        xlabel="γ̂ shift (control steps; < 0 advances, > 0 delays)", ylabel="task success (%)", ylim=(0, 100)
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
