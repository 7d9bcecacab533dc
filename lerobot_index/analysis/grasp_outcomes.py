"""How grasped episodes fail: the object let go before the task succeeded, or still held at the time limit.

P(T|G) says how often a secure grasp becomes a success, not why it does not. An episode that grasped (the
funnel's secure hold) and failed ends in one of two ways:
- **released**: no grasp contact at its last step. The hand opened, or the object slipped, before the task
  was done: a hand that opens too early, or an arm that places it wrongly and lets go;
- **held**: the object still grasped when the episode ran out of time. The arm never brought it to its goal.
Counts come from the per-step `grasp` flag of `lerobot-index eval`'s episodes.
"""

from __future__ import annotations

from lerobot_index.analysis.intervals import wilson_interval

OUTCOMES = ("released", "held")


def grasp_outcome(episode: dict) -> str | None:
    """'released' / 'held' for an episode that grasped and failed its task; None for any other."""
    funnel = episode["funnel"]
    if not funnel["grasped"] or funnel["succeeded"]:
        return None
    return "held" if episode["steps"][-1]["grasp"] else "released"


def grasp_outcomes(episodes: list[dict]) -> dict:
    """{"grasped": n, "failed": n, "released": n, "held": n} over `episodes`."""
    outcomes = [grasp_outcome(e) for e in episodes]
    counts = {o: outcomes.count(o) for o in OUTCOMES}
    grasped = sum(bool(e["funnel"]["grasped"]) for e in episodes)
    return {"grasped": grasped, "failed": sum(counts.values()), **counts}


def outcomes_table(policies: dict[str, list[dict]]) -> dict:
    """{policy: {"tasks": {task: grasp_outcomes}, "pooled": grasp_outcomes}}."""
    table = {}
    for name, episodes in policies.items():
        tasks = list(dict.fromkeys(e["task"] for e in episodes))
        per_task = {t: grasp_outcomes([e for e in episodes if e["task"] == t]) for t in tasks}
        table[name] = {"tasks": per_task, "pooled": grasp_outcomes(episodes)}
    return table


def markdown(table: dict) -> str:
    tasks = list(dict.fromkeys(t for row in table.values() for t in row["tasks"]))
    header = ["Method", *tasks, "All tasks", "released (% of grasped)"]
    lines = [
        "Episodes that grasped but failed the task, as released / held at the time limit (counts); the last "
        "column: the released ones as a share of all grasped episodes [95 % Wilson interval].",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for name, row in table.items():
        cells = [name]
        for group in (*(row["tasks"].get(t) for t in tasks), row["pooled"]):
            cells.append("–" if group is None else f"{group['released']} / {group['held']}")
        pooled = row["pooled"]
        interval = wilson_interval(pooled["released"], pooled["grasped"])
        if interval is None:
            cells.append("–")
        else:
            share = 100 * pooled["released"] / pooled["grasped"]
            cells.append(f"{share:.1f} [{100 * interval[0]:.0f}–{100 * interval[1]:.0f}]")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
