"""`lerobot-index funnel`: the paper's cumulative-success table and pooled conversion rates.

Input: one or several `lerobot-index eval` output folders (their `episodes.json`), one per policy. Output,
as the paper reports it (Table "Cumulative simulation success", Fig. "Pooled reach-grasp-task
conversion"):
- per task and policy SR_reach / SR_grasp / SR_task in %, from integer counts over that task's episodes;
- "Average": the unweighted mean of the per-task rates;
- pooled over all tasks' episodes: P(G|R) = N_{R∧G} / N_R and P(T|G) = N_{G∧T} / N_G, from integer counts.
Every rate is computed from counts and rounded once, when printed, with its 95 % Wilson interval
(`CI95`; the markdown shows it for SR_task and the pooled rates).
"""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_index.analysis.intervals import funnel_with_intervals

STAGES = ("SR_reach", "SR_grasp", "SR_task")


def load_episodes(eval_dir: Path) -> list[dict]:
    path = Path(eval_dir) / "episodes.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: expected the output folder of `lerobot-index eval`")
    return json.loads(path.read_text())


def funnel_table(policies: dict[str, list[dict]]) -> dict:
    """{policy: {"tasks": {task: pooled_funnel}, "average": {SR_*: mean of task rates}, "pooled": ...}}."""
    table = {}
    for name, episodes in policies.items():
        tasks = list(dict.fromkeys(e["task"] for e in episodes))
        per_task = {t: funnel_with_intervals([e for e in episodes if e["task"] == t]) for t in tasks}
        average = {s: sum(per_task[t][s] for t in tasks) / len(tasks) for s in STAGES} if tasks else {}
        table[name] = {"tasks": per_task, "average": average, "pooled": funnel_with_intervals(episodes)}
    return table


def _pct(rate: float | None) -> str:
    return "–" if rate is None else f"{100 * rate:.1f}"


def _pct_ci(funnel: dict, rate: str) -> str:
    """ "72.0 [58.3–82.5]": the rate and its 95 % interval, in %."""
    interval = funnel.get("CI95", {}).get(rate)
    if funnel[rate] is None or interval is None:
        return _pct(funnel[rate])
    return f"{_pct(funnel[rate])} [{100 * interval[0]:.0f}–{100 * interval[1]:.0f}]"


def markdown(table: dict) -> str:
    tasks = list(dict.fromkeys(t for row in table.values() for t in row["tasks"]))
    header = ["Method", *tasks, "Average", "P(G|R)", "P(T|G)", "episodes"]
    lines = [
        "SR_reach / SR_grasp / SR_task (%) per task; P(G|R), P(T|G) pooled over all episodes (%); "
        "[95 % Wilson intervals].",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for name, row in table.items():
        cells = [name]
        for task in tasks:
            funnel = row["tasks"].get(task)
            if funnel:
                cells.append(
                    f"{_pct(funnel['SR_reach'])} / {_pct(funnel['SR_grasp'])} / {_pct_ci(funnel, 'SR_task')}"
                )
            else:
                cells.append("–")
        cells.append(" / ".join(_pct(row["average"].get(s)) for s in STAGES))
        pooled = row["pooled"]
        cells += [_pct_ci(pooled, "P(G|R)"), _pct_ci(pooled, "P(T|G)"), str(pooled["counts"]["episodes"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(table: dict, path: Path) -> Path:
    """Grouped bars: per task (and Average) reach / grasp / task success of every policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    tasks = list(dict.fromkeys(t for row in table.values() for t in row["tasks"]))
    groups = [*tasks, "Average"]
    fig, axes = plt.subplots(1, len(groups), figsize=(3.2 * len(groups), 3.4), sharey=True, squeeze=False)
    width = 0.8 / max(len(table), 1)
    for ax, group in zip(axes[0], groups, strict=True):
        for i, (name, row) in enumerate(table.items()):
            rates = row["average"] if group == "Average" else row["tasks"].get(group, {})
            values = [100 * (rates.get(s) or 0.0) for s in STAGES]
            ax.bar(np.arange(3) + i * width, values, width, label=name)
        ax.set_xticks(np.arange(3) + width * (len(table) - 1) / 2, ["reach", "grasp", "task"])
        ax.set_title(group)
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("cumulative success (%)")
    axes[0][-1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def funnel_report(eval_dirs: dict[str, Path], output_dir: Path) -> dict:
    """Write funnel.md, funnel_table.json and funnel.png for the named eval folders."""
    output_dir.mkdir(parents=True, exist_ok=True)
    table = funnel_table({name: load_episodes(d) for name, d in eval_dirs.items()})
    (output_dir / "funnel_table.json").write_text(json.dumps(table, indent=2) + "\n")
    (output_dir / "funnel.md").write_text(markdown(table))
    plot(table, output_dir / "funnel.png")
    return table
