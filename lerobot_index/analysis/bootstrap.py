"""Intervals over training seeds and evaluation episodes, and paired differences between methods.

A Wilson interval (`intervals.py`) treats every episode as an independent trial. That holds for one
trained policy. With several training seeds it does not: episodes of one seed share that seed's luck, and
pooling them hides it. Here a two-level bootstrap resamples a method's training seeds and, within each task,
its evaluation episodes.

Every method of a comparison is evaluated on the same episode seeds, so two methods are compared *paired*:
each bootstrap draw takes the same evaluation episodes for both, and the difficulty of an episode (where
the object spawned) cancels in their difference. Training seeds are not paired: seed 1 of one method has
nothing in common with seed 1 of another, so each method draws its own.

Statistics: task success averaged over tasks (the table's "Average"), task success per task, and the pooled
conversion rates P(G|R) and P(T|G). Intervals are percentile intervals of the draws.
"""

from __future__ import annotations

import numpy as np

FLAGS = ("reached", "grasped", "succeeded")
AVERAGE = "SR_task (average)"
CONDITIONALS = ("P(G|R)", "P(T|G)")
DRAWS = 10_000


def outcome_array(seeds: list[list[dict]], name: str) -> tuple[np.ndarray, list[tuple[str, int]]]:
    """(flags[seed, task, episode, reach/grasp/task], the (task, eval seed) of each task's episodes in
    order) from one method's eval records, one list per training seed. Every training seed must have been
    evaluated on the same episodes, and every task on as many."""
    keys = None
    arrays = []
    for records in seeds:
        ordered = sorted(records, key=lambda e: (e["task"], e["seed"]))
        mine = [(e["task"], e["seed"]) for e in ordered]
        if keys is None:
            keys = mine
        elif mine != keys:
            raise ValueError(f"{name}: its training seeds were evaluated on different episodes")
        arrays.append([[bool(e["funnel"][f]) for f in FLAGS] for e in ordered])
    if keys is None:
        raise ValueError(f"{name}: no evaluated training seed")
    tasks = list(dict.fromkeys(task for task, _ in keys))
    per_task = {t: sum(1 for task, _ in keys if task == t) for t in tasks}
    if len(set(per_task.values())) != 1:
        raise ValueError(f"{name}: tasks have different numbers of eval episodes ({per_task})")
    shape = (len(seeds), len(tasks), per_task[tasks[0]], len(FLAGS))
    return np.asarray(arrays, dtype=bool).reshape(shape), keys


def statistics(flags: np.ndarray, tasks: list[str]) -> dict[str, np.ndarray]:
    """Every statistic of flags[..., seed, task, episode, flag], over its last four axes."""
    reach, grasp, task = flags[..., 0], flags[..., 1], flags[..., 2]
    per_task = task.mean(axis=(-3, -1))  # mean over seeds and episodes: [..., task]
    with np.errstate(invalid="ignore", divide="ignore"):
        stats = {
            AVERAGE: per_task.mean(axis=-1),
            "P(G|R)": (reach & grasp).sum(axis=(-3, -2, -1)) / reach.sum(axis=(-3, -2, -1)),
            "P(T|G)": (grasp & task).sum(axis=(-3, -2, -1)) / grasp.sum(axis=(-3, -2, -1)),
        }
    stats.update({f"SR_task {t}": per_task[..., i] for i, t in enumerate(tasks)})
    return stats


def _resample(flags: np.ndarray, seed_idx: np.ndarray, episode_idx: np.ndarray) -> np.ndarray:
    """flags[seed, task, episode, flag] drawn at seed_idx[draw, seed] and episode_idx[draw, task, episode]:
    [draw, seed, task, episode, flag]."""
    n_tasks = flags.shape[1]
    task_idx = np.arange(n_tasks)[None, None, :, None]
    return flags[seed_idx[:, :, None, None], task_idx, episode_idx[:, None, :, :]]


def _summary(point: float, draws: np.ndarray) -> dict:
    valid = draws[~np.isnan(draws)]
    if np.isnan(point) or valid.size == 0:
        return {"value": None, "CI95": None}
    low, high = np.percentile(valid, [2.5, 97.5])
    return {"value": round(float(point), 4), "CI95": [round(float(low), 4), round(float(high), 4)]}


def seed_episode_bootstrap(
    methods: dict[str, list[list[dict]]],
    reference: str,
    pairs: list[tuple[str, str]] = (),
    draws: int = DRAWS,
    seed: int = 0,
) -> dict:
    """Each method's statistics with their two-level bootstrap intervals, each other method's paired
    difference from `reference` (method minus reference), and the paired difference a − b of each (a, b)
    of `pairs` whose two methods are both given (the same draws). `methods`: {label: [one eval record list
    per training seed]}, every method evaluated on the same episodes."""
    if reference not in methods:
        raise ValueError(f"reference {reference!r} is not one of the methods {sorted(methods)}")
    arrays = {}
    keys = None
    for label, seeds in methods.items():
        arrays[label], mine = outcome_array(seeds, label)
        if keys is None:
            keys = mine
        elif mine != keys:
            raise ValueError(f"{label} was evaluated on other episodes than {next(iter(methods))}")
    tasks = list(dict.fromkeys(task for task, _ in keys))
    rng = np.random.default_rng(seed)
    n_tasks, n_episodes = arrays[reference].shape[1:3]
    episode_idx = rng.integers(0, n_episodes, size=(draws, n_tasks, n_episodes))  # shared: paired
    points, sampled = {}, {}
    for label, flags in arrays.items():
        seed_idx = rng.integers(0, flags.shape[0], size=(draws, flags.shape[0]))  # each method its own
        points[label] = statistics(flags, tasks)
        sampled[label] = statistics(_resample(flags, seed_idx, episode_idx), tasks)

    def difference(a: str, b: str) -> dict:
        return {
            k: _summary(float(points[a][k] - points[b][k]), sampled[a][k] - sampled[b][k]) for k in points[a]
        }

    return {
        "reference": reference,
        "draws": draws,
        "training_seeds": {label: int(flags.shape[0]) for label, flags in arrays.items()},
        "rates": {
            label: {k: _summary(float(points[label][k]), sampled[label][k]) for k in points[label]}
            for label in arrays
        },
        "differences": {label: difference(label, reference) for label in arrays if label != reference},
        "pairs": [
            {"minuend": a, "subtrahend": b, "differences": difference(a, b)}
            for a, b in pairs
            if a in arrays and b in arrays
        ],
    }


def markdown(result: dict, tasks: list[str]) -> str:
    """The bootstrap's table: each method's average task success and its differences from the reference,
    in percentage points with 95 % intervals."""
    reference = result["reference"]
    columns = [AVERAGE, "P(G|R)", "P(T|G)", *(f"SR_task {t}" for t in tasks)]
    lines = [
        f"Two-level bootstrap ({result['draws']} draws: training seeds, then each task's eval episodes, the "
        f"same episodes for every method). {AVERAGE} in %; the Δ columns: the method minus "
        f"{reference}, in points, **bold** where the 95 % interval excludes 0.",
        "",
        f"| Method | seeds | {AVERAGE} | " + " | ".join(f"Δ {c}" for c in columns) + " |",
        "|---|---|---|" + "---|" * len(columns),
    ]
    for label, rates in result["rates"].items():
        differences = result["differences"].get(label)
        deltas = (
            ["reference"] + ["–"] * (len(columns) - 1)
            if differences is None
            else [_difference_cell(differences[c]) for c in columns]
        )
        cells = [label, str(result["training_seeds"][label]), _rate_cell(rates[AVERAGE]), *deltas]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _rate_cell(summary: dict) -> str:
    if summary["value"] is None:
        return "–"
    low, high = summary["CI95"]
    return f"{100 * summary['value']:.1f} [{100 * low:.0f}–{100 * high:.0f}]"


def _difference_cell(summary: dict) -> str:
    if summary["value"] is None:
        return "–"
    low, high = summary["CI95"]
    value = f"{100 * summary['value']:+.1f}"
    if low > 0 or high < 0:
        value = f"**{value}**"
    return f"{value} [{100 * low:+.0f}, {100 * high:+.0f}]"
