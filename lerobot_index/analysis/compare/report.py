"""The comparison's table, plot and results files from the eval records of its runs."""

from __future__ import annotations

import json
import sys
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

from lerobot_index.analysis.bootstrap import markdown as bootstrap_markdown
from lerobot_index.analysis.bootstrap import seed_episode_bootstrap
from lerobot_index.analysis.compare.claims import claims_markdown, evaluate_claims
from lerobot_index.analysis.grasp_outcomes import markdown as outcomes_markdown
from lerobot_index.analysis.grasp_outcomes import outcomes_table
from lerobot_index.steps import machine, now, read_record

if TYPE_CHECKING:
    from lerobot_index.analysis.compare.pipeline import Comparison


def write_report(comparison: Comparison) -> dict:
    """The table of every run evaluated so far (all of them once the comparison has finished), written to
    OUT/results.json, results.md and funnel.png."""
    from lerobot_index.analysis.funnel_report import funnel_table, load_episodes, markdown, plot

    c = comparison.config
    done = [s for s in comparison.steps() if comparison.is_done(s)]
    timings = {s.folder: read_record(comparison.out / s.folder)["wall_s"] for s in done}
    evaluated = [name for name in c.runs if f"runs/{name}/eval" in timings]
    if not evaluated:
        raise RuntimeError(f"no run of {comparison.out} has been evaluated yet: nothing to report")
    episodes = {name: load_episodes(comparison.run_dir(name) / "eval") for name in evaluated}
    seeds = {name: [(e["task"], e["seed"]) for e in eps] for name, eps in episodes.items()}
    reference = next(iter(seeds.values()))
    differing = [name for name, s in seeds.items() if s != reference]
    if differing:
        raise RuntimeError(f"runs {differing} were evaluated on other episodes than the others")
    pooled: dict[str, list] = {}  # the training seeds of one method pool under its label
    by_seed: dict[str, list] = {}
    for name, eps in episodes.items():
        pooled.setdefault(c.runs[name].label, []).extend(eps)
        by_seed.setdefault(c.runs[name].label, []).append(eps)
    table = funnel_table(pooled)
    after_grasp = outcomes_table(pooled)
    # every method against the first run's: the comparison's first run is the method under test
    pairs = [(claim.better, claim.worse) for claim in c.claims]
    bootstrap = seed_episode_bootstrap(by_seed, reference=c.runs[evaluated[0]].label, pairs=pairs)
    claims = evaluate_claims(c.claims, bootstrap["pairs"])
    plot(table, comparison.out / "funnel.png")
    sweep = sweep_bootstrap = None
    if c.sweep_run is not None and (comparison.out / "sweep_gamma" / "sweep.json").is_file():
        sweep = json.loads((comparison.out / "sweep_gamma" / "sweep.json").read_text())
        sweep_bootstrap = _sweep_differences(comparison.out / "sweep_gamma", sweep["offsets"])
    results = {
        "table": table,
        "after_grasp": after_grasp,
        "bootstrap": bootstrap,
        "claims": claims,
        "runs": {
            name: {**asdict(run), "seed": c.run_seed(name), "updates": comparison.updates(name)}
            for name, run in c.runs.items()
        },
        "training_seeds": {
            label: sorted(c.run_seed(n) for n in evaluated if c.runs[n].label == label) for label in pooled
        },
        "checkpoints": {name: _chosen_checkpoint(comparison, name) for name in evaluated},
        "not_evaluated": [name for name in c.runs if name not in evaluated],
        "eval_seeds": {t: sorted({s for task, s in reference if task == t}) for t in c.task_names},
        "sweep_gamma": sweep,
        "sweep_gamma_bootstrap": sweep_bootstrap,
        "wall_s": timings,
        "config": asdict(c),
        "config_file": str(comparison.config_file) if comparison.config_file else None,
        "command": " ".join(sys.argv),
        "git": comparison.commit,
        "machine": machine(),
        "finished": now(),
    }
    (comparison.out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    tables = markdown(table), outcomes_markdown(after_grasp), bootstrap_markdown(bootstrap, c.task_names)
    (comparison.out / "results.md").write_text(_results_markdown(results, *tables))
    return results


def _sweep_differences(sweep_dir: Path, offsets: list[int]) -> dict | None:
    """Each γ̂ shift's task success against no shift, paired on the sweep's episode seeds (the paper: success
    peaks at 0); None for a sweep without offset 0."""
    from lerobot_index.analysis.funnel_report import load_episodes
    from lerobot_index.analysis.sweep_gamma import offset_dir

    if 0 not in offsets:
        return None
    by_offset = {f"{k:+d}": [load_episodes(offset_dir(sweep_dir, k))] for k in offsets}
    return seed_episode_bootstrap(by_offset, reference="+0")


def _chosen_checkpoint(comparison: Comparison, name: str) -> dict:
    """Which checkpoint run `name` was evaluated with: the step of the last stage and, where validation
    rollouts chose it, every candidate's task successes on the validation seeds."""
    if not comparison.config.validation_episodes:
        return {"step": "last", "validation_task_successes": None}
    summary = read_record(comparison.out / comparison.select_step(name))["summary"]
    return {"step": summary["chosen"], "validation_task_successes": summary["task_successes"]}


def _results_markdown(results: dict, table_md: str, after_grasp_md: str, bootstrap_md: str) -> str:
    c = results["config"]
    git = results["git"]
    lines = [
        "# lerobot-index compare",
        "",
        f"- command: `{results['command']}`",
        f"- commit: `{git['commit']}`" + (" (uncommitted changes)" if git["dirty"] else ""),
        f"- machine: {json.dumps(results['machine'])}",
        "- data: "
        + ", ".join(f"{t['task']} {t['demos']} demos" for t in c["tasks"])
        + f" ({c['hand']}, "
        + (f"{c['image_size']}² cameras" if c["use_cameras"] else "no cameras")
        + f", environment state {c['environment_state'] or 'none'}); batch {c['batch_size']}, device "
        f"{c['device']}; training seeds per method: "
        + ", ".join(f"{label} {seeds}" for label, seeds in results["training_seeds"].items()),
        f"- eval: {c['eval_episodes']} episodes per task, seeds {c['eval_seed']}–"
        f"{c['eval_seed'] + c['eval_episodes'] - 1}, the same for every run; "
        + (
            f"each run's checkpoint chosen among its last stage's on {c['validation_episodes']} validation "
            f"episodes per task (seeds {c['validation_seed']}–"
            f"{c['validation_seed'] + c['validation_episodes'] - 1})"
            if c["validation_episodes"]
            else "each run's last checkpoint"
        ),
        "",
        "## Funnel",
        "",
        table_md,
        *(
            [f"Not evaluated yet: {', '.join(results['not_evaluated'])}.", ""]
            if results["not_evaluated"]
            else []
        ),
        "![funnel](funnel.png)",
        "",
        "## After the grasp",
        "",
        after_grasp_md,
        "## Seeds, episodes and differences",
        "",
        bootstrap_md,
        *(["## The paper's claims", "", claims_markdown(results["claims"])] if results["claims"] else []),
        "## Runs",
        "",
        "| run | seed | stages (preset: updates) | checkpoint (validation successes) | wall (min) |",
        "|---|---|---|---|---|",
    ]
    for name, run in results["runs"].items():
        walls = {k: v for k, v in results["wall_s"].items() if k.startswith(f"runs/{name}/")}
        presets = [run["stage1"] or "", run["stage2"] or ""][: len(run["updates"])]
        stages = [f"{p}: {n}" for p, n in zip(presets, run["updates"], strict=True) if p]
        if run["stage1_from"]:
            stages.insert(0, f"Stage 1 of {run['stage1_from']}")
        if run["eval_of"]:
            changed = ", ".join(f"{k}={v}" for k, v in run["eval_overrides"].items())
            stages = [f"the checkpoint of `{run['eval_of']}`, evaluated with {changed or 'its settings'}"]
        wall = " + ".join(f"{k.rsplit('/', 1)[1]} {v / 60:.1f}" for k, v in walls.items())
        lines.append(
            f"| {run['label']} (`{name}`) | {run['seed']} | {', '.join(stages)} | "
            f"{_checkpoint_cell(results['checkpoints'].get(name))} | {wall} |"
        )
    sweep = results["sweep_gamma"]
    if sweep:
        offsets = sweep["offsets"]
        lines += [
            "",
            "## γ̂ timing sweep (full model)",
            "",
            "Task success (%) vs γ̂ shift in control steps (< 0 advances, > 0 delays); the same seeds at "
            "every offset.",
            "",
            "| task | " + " | ".join(f"{k:+d}" for k in offsets) + " |",
            "|---|" + "---|" * len(offsets),
        ]
        tasks = list(sweep["tasks"])
        for task, by_offset in sweep["tasks"].items():
            rates = [by_offset[str(k)]["SR_task"] for k in offsets]
            lines.append(
                f"| {task} | " + " | ".join("–" if r is None else f"{100 * r:.0f}" for r in rates) + " |"
            )
        lines += ["", "![sweep](sweep_gamma/sweep.png)"]
        if results["sweep_gamma_bootstrap"]:
            lines += [
                "",
                "Each shift against none:",
                "",
                bootstrap_markdown(results["sweep_gamma_bootstrap"], tasks),
            ]
    return "\n".join(lines) + "\n"


def _checkpoint_cell(chosen: dict | None) -> str:
    if chosen is None:
        return "–"
    successes = chosen["validation_task_successes"]
    if not successes:
        return chosen["step"]
    return ", ".join(
        f"**{step}**: {n}" if step == chosen["step"] else f"{step}: {n}" for step, n in successes.items()
    )
