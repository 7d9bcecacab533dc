"""`lerobot-index demo`: the main job on the embedded default data, as a list of resumable stages.

Target pipeline: scripted demonstrations -> convert -> train Stage 1 -> train Stage 2 -> eval -> report.
Each stage writes a `.done` marker in its folder, so a rerun skips what is finished. Stages whose
implementation has not landed yet are reported as such, never faked.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from lerobot_index.training import last_checkpoint, lerobot_train

logger = logging.getLogger(__name__)


@dataclass
class Stage:
    name: str
    run: Callable[[Path, bool], dict] | None
    """(stage_dir, quick) -> summary dict; None while the stage is not implemented yet."""
    pending: str = ""
    """What is missing, for a stage without an implementation."""


def _hand_intent_stage(stage_dir: Path, quick: bool) -> dict:
    """Aperture and γ of both hand models along a closing sweep: the γ signal every later stage uses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from lerobot_index.intent import IntentBounds, get_hand_model, list_hand_models

    closure = np.linspace(-1.0, 1.0, 41 if quick else 201)
    summary: dict = {}
    fig, (ax_d, ax_g) = plt.subplots(1, 2, figsize=(10, 3.8))
    for name in list_hand_models():
        hand = get_hand_model(name)
        action = np.stack([closure] * 5 + [np.ones_like(closure)], axis=-1)  # thumb rotated to oppose
        d = hand.aperture(hand.normalized_to_joints(action))
        turn = int(np.argmin(d))
        # Closed reference = the pose where thumb and fingertips meet (the tightest grasp of this sweep),
        # not the joint-limit pose: past the turning point the fingers curl by the thumb and d grows again.
        bounds = IntentBounds(d_min=float(d[turn]), d_max=float(d[0]))
        g = bounds.gamma(d[: turn + 1])
        ax_d.plot(closure, 1000 * d, label=f"{name} ({hand.spec.robosuite_gripper})")
        ax_d.axvline(closure[turn], ls=":", lw=0.8, color=ax_d.lines[-1].get_color())
        ax_g.plot(closure[: turn + 1], g, label=name)
        summary[name] = {
            "aperture_open_mm": round(1000 * float(d[0]), 1),
            "aperture_min_mm": round(1000 * float(d[turn]), 1),
            "closure_at_min": round(float(closure[turn]), 3),
            "aperture_closed_mm": round(1000 * float(d[-1]), 1),
            "gamma_monotonic_to_min": bool(np.all(np.diff(g) >= 0)),
        }
    ax_d.set(
        xlabel="hand closure command (robosuite, -1 open .. +1 closed)", ylabel="virtual aperture d_v (mm)"
    )
    ax_g.set(xlabel="hand closure command", ylabel="γ", title="γ up to the closed reference")
    for ax in (ax_d, ax_g):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(stage_dir / "aperture_gamma.png", dpi=120)
    plt.close(fig)
    (stage_dir / "hand_intent.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _collect_stage(stage_dir: Path, quick: bool) -> dict:
    """Scripted Lift demonstrations (GR-1 + FDH-6) into a robosuite demo.hdf5; resumable if interrupted."""
    from lerobot_index.experts.collect import collect

    return collect("Lift", "fdh6", episodes=scale(quick).demos, out=stage_dir / "lift_fdh6.hdf5", seed=0)


DEMO_REPO_ID = "local/index_demo_lift"
DEMO_IMAGE_SIZE = 64
"""Rendered camera size of the demo dataset: the tiny backbone's input size (rendering costs the same at
64² and 128² here; decoding and training do not)."""


@dataclass(frozen=True)
class Scale:
    demos: int
    train_steps_stage1: int
    train_steps_stage2: int
    batch_size: int
    eval_episodes: int
    eval_episode_length: int | None


QUICK = Scale(
    demos=3, train_steps_stage1=4, train_steps_stage2=4, batch_size=4, eval_episodes=1, eval_episode_length=30
)
FULL = Scale(
    demos=30,
    train_steps_stage1=1500,
    train_steps_stage2=1000,
    batch_size=32,
    eval_episodes=20,
    eval_episode_length=None,
)
"""Measured on the 2-core CPU (20 unseen Lift episodes): with the open-hand demos (they wait ~30 frames for
the hand's pre-shape; 3656 frames) 1500 + 1000 updates lifted the cube 7 times in each of three runs (the
same data and training seed; 25 min from a fresh clone) and 6 and 5 times with earlier versions of those
demos, 2000 + 700 once, and batch 16 with 3000 + 2000 updates (the same samples seen) twice (reach 4);
ready-hand demos (`collect --ready-hand`, no wait) lifted it once, the fingers closing ~10 steps early.
Training seed 1 instead of 0 (same data, same budget) lifted it 0 times (reach 10, grasp 1): the spread
over training seeds is wide. The misses cluster at cubes placed at world x > 1.5 cm (`report/placements.png`),
where the expert succeeds. Learning rates of 5e-4 (5 of 20), ±4-pixel frame shifts (5 and 2 of 20 with
training seeds 0 and 1), 60 demos (1 of 20), a 25° global camera (6 of 20) and 3000 + 2000 updates at batch
32 (0 of 20) did not close that gap (README, "Where it fails"). Reading samples in the training process
(`--num_workers=0`) trains in 9.6 instead of 16.7 min; its fresh-clone run, the same updates on batches in
another order, lifted the cube twice (reach 4): another draw of the same wide spread.
With the cube's pose as an input (`convert --environment-state object`, this commit's demo) the same budget
grasped 16 of 20 and lifted 5, and with the 5x learning rates of `_train_flags` it lifted 9 (grasp 15): the
image encoder's poor localisation was the gap; the remaining misses grasp the cube off-centre and hold it on
the table."""


def scale(quick: bool) -> Scale:
    return QUICK if quick else FULL


def demo_dataset_root(output_dir: Path) -> Path:
    return output_dir / "convert" / "dataset"


def _convert_stage(stage_dir: Path, quick: bool) -> dict:
    """The collected demo.hdf5 -> LeRobotDataset v3 with γ (signed aperture: the scripted FDH-6 top pinch
    closes with the thumb under the palm, where the paper's d_v carries no timing; see README)."""
    from lerobot_index.converters.convert import EXIT_OK, ConvertOptions, convert

    source = stage_dir.parent / "collect" / "lift_fdh6.hdf5"
    options = ConvertOptions(
        repo_id=DEMO_REPO_ID,
        root=demo_dataset_root(stage_dir.parent),
        image_size=DEMO_IMAGE_SIZE,
        # PNG frames, not videos: decoding two AV1 streams per sample took the training's data loader
        # longer than the tiny model's update on two cores
        use_videos=False,
        # The cube's pose as a policy input: the tiny image encoder, trained from scratch on 30 demos, does
        # not localise a 3-pixel cube well enough to reach it (README, "Where it fails")
        environment_state="object",
        aperture="signed",
        workers=1 if quick else 2,
        resume=True,  # a rerun after an interruption continues it
    )
    result = convert([source], options)
    if result.exit_code != EXIT_OK:
        raise RuntimeError(
            f"conversion of {source} did not complete (exit {result.exit_code}); see its report"
        )
    return {"episodes": result.episodes, "frames": result.frames, "root": str(result.root)}


def _train_flags(stage_dir: Path, quick: bool, steps: int) -> list[str]:
    s = scale(quick)
    return [
        f"--dataset.repo_id={DEMO_REPO_ID}",
        f"--dataset.root={demo_dataset_root(stage_dir.parent)}",
        "--dataset.video_backend=pyav",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        f"--steps={steps}",
        f"--batch_size={s.batch_size}",
        f"--save_freq={max(steps // 3, 1)}",
        f"--log_freq={max(steps // 30, 1)}",
        # Samples are read in the training process: a loader worker and the 2-thread update share the two
        # cores and slow each other (0.28 + 0.05 s per Stage-1 update with 1 worker, 0.11 + 0.05 with 0 and
        # the per-column chunk query of `lerobot_compat`; benchmarks/results/delta_query.json)
        "--num_workers=0",
        "--seed=0",
        # 1500 + 1000 updates is a short schedule: 5x the default learning rates (after 100 warm-up steps)
        # lifted the cube 9 times in 20 against 5 (benchmarks/results/demo_variants.json)
        "--policy.lr=5e-4",
        "--policy.backbone_lr=5e-4",
        "--policy.decoder_lr=5e-4",
        "--policy.scheduler_warmup_steps=100",
    ]


def checkpoint(stage_dir: Path) -> Path:
    return last_checkpoint(stage_dir / "train")


def _train_stage1_stage(stage_dir: Path, quick: bool) -> dict:
    """Tiny InDex Stage 1 (backbone + EEF–γ flow head) with lerobot-train."""
    steps = scale(quick).train_steps_stage1
    lerobot_train(
        stage_dir / "train",
        ["--policy.type=index", "--policy.stage=1", *_train_flags(stage_dir, quick, steps)],
    )
    return {"checkpoint": str(checkpoint(stage_dir)), "steps": steps}


def _train_stage2_stage(stage_dir: Path, quick: bool) -> dict:
    """Stage 2 (diffusion hand decoder on the predicted Stage-1 chunks) from the Stage-1 checkpoint."""
    steps = scale(quick).train_steps_stage2
    stage1 = checkpoint(stage_dir.parent / "train_stage1")
    flags = [f"--policy.path={stage1}", "--policy.stage=2", *_train_flags(stage_dir, quick, steps)]
    lerobot_train(stage_dir / "train", flags)
    return {"checkpoint": str(checkpoint(stage_dir)), "steps": steps}


def _eval_stage(stage_dir: Path, quick: bool) -> dict:
    """The trained policy on robosuite Lift through LeRobot's rollout, with the funnel record and a rerun
    recording of the first episode."""
    from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy

    s = scale(quick)
    summary = evaluate_policy(
        EvalSettings(
            policy_path=checkpoint(stage_dir.parent / "train_stage2"),
            output_dir=stage_dir,
            tasks=["Lift"],
            n_episodes=s.eval_episodes,
            episode_length=s.eval_episode_length,
            max_videos=4,
            max_recordings=1,
            workers=2,  # one renderer + single-threaded policy per core; records as with one worker
        )
    )
    return {"Lift": summary["per_task"]["Lift"]}


def _report_stage(stage_dir: Path, quick: bool) -> dict:
    """Funnel table and plot, contact-aligned γ̂ traces, outcomes by object placement, a rerun recording
    of a demonstration."""
    from lerobot_index.analysis.contact_aligned import contact_aligned_report
    from lerobot_index.analysis.funnel_report import funnel_report
    from lerobot_index.analysis.gamma_traces import plot_gamma_traces
    from lerobot_index.analysis.placements import plot_placement_outcomes
    from lerobot_index.analysis.viz import record_dataset_episode

    root = stage_dir.parent
    table = funnel_report({"InDex (tiny)": root / "eval"}, stage_dir)
    aligned = contact_aligned_report({"InDex (tiny)": root / "eval"}, stage_dir)
    plot_gamma_traces(root / "eval", stage_dir / "gamma_traces.png")
    placements = plot_placement_outcomes(root / "eval", stage_dir / "placements.png")
    record_dataset_episode(DEMO_REPO_ID, demo_dataset_root(root), 0, stage_dir / "demo_episode_0.rrd")
    return {
        "funnel": table["InDex (tiny)"]["pooled"],
        "contact_aligned_rollouts": aligned["InDex (tiny)"]["rollouts"],
        "outcomes_by_task": placements,
    }


STAGES: list[Stage] = [
    Stage("hand_intent", _hand_intent_stage),
    Stage("collect", _collect_stage),
    Stage("convert", _convert_stage),
    Stage("train_stage1", _train_stage1_stage),
    Stage("train_stage2", _train_stage2_stage),
    Stage("eval", _eval_stage),
    Stage("report", _report_stage),
]


def run_demo(output_dir: Path, quick: bool = False) -> int:
    output_dir.mkdir(parents=True, exist_ok=True)
    report: dict = {"quick": quick, "stages": {}}
    for stage in STAGES:
        stage_dir = output_dir / stage.name
        marker = stage_dir / ".done"
        if stage.run is None:
            logger.warning("stage %-12s NOT AVAILABLE YET: %s", stage.name, stage.pending)
            report["stages"][stage.name] = {"status": "not implemented yet", "missing": stage.pending}
            continue
        if marker.is_file():
            logger.info("stage %-12s already done (%s), skipped", stage.name, stage_dir)
            report["stages"][stage.name] = {"status": "done (cached)", **json.loads(marker.read_text())}
            continue
        stage_dir.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        logger.info("stage %-12s running ...", stage.name)
        summary = stage.run(stage_dir, quick)
        result = {"seconds": round(time.perf_counter() - start, 2), "summary": summary}
        marker.write_text(json.dumps(result) + "\n")
        report["stages"][stage.name] = {"status": "done", **result}
    (output_dir / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    _write_markdown(output_dir, report)
    missing = [n for n, s in report["stages"].items() if s["status"] == "not implemented yet"]
    logger.info("report: %s", output_dir / "index.md")
    if missing:
        logger.warning(
            "the main job is incomplete: %d of %d stages not implemented yet", len(missing), len(STAGES)
        )
    return 0


def _write_markdown(output_dir: Path, report: dict) -> None:
    lines = ["# lerobot-index demo report", ""]
    for name, info in report["stages"].items():
        lines.append(
            f"- **{name}**: {info['status']}" + (f" — {info['missing']}" if "missing" in info else "")
        )
    artefacts = [
        ("hand_intent/aperture_gamma.png", "aperture and γ of the hand models along a closing sweep"),
        ("report/funnel.png", "reach / grasp / task funnel of the trained policy"),
        ("report/gamma_traces.png", "γ̂ of every evaluated rollout"),
        ("report/contact_aligned.png", "γ̂, hand closure and contacts aligned to first contact"),
        ("report/placements.png", "each rollout's deepest funnel event at its object's initial position"),
    ]
    for rel, caption in artefacts:
        if (output_dir / rel).is_file():
            lines += ["", f"### {caption}", "", f"![{caption}]({rel})"]
    if (output_dir / "report" / "funnel.md").is_file():
        lines += ["", "### Funnel table", "", (output_dir / "report" / "funnel.md").read_text()]
    links = [
        ("report/demo_episode_0.rrd", "rerun recording of demonstration 0 (`rerun <file>`)"),
        (
            "eval/recordings/Lift/eval_episode_0.rrd",
            "rerun recording of eval rollout 0, with γ̂ and the funnel",
        ),
    ]
    links += [
        (str(p.relative_to(output_dir)), "eval video") for p in sorted(output_dir.glob("eval/videos/*/*.mp4"))
    ]
    links += [("eval/episodes.json", "per-episode eval records"), ("eval/funnel.json", "funnel counts")]
    present = [(rel, text) for rel, text in links if (output_dir / rel).is_file()]
    if present:
        lines += ["", "### Files", ""] + [f"- [{rel}]({rel}): {text}" for rel, text in present]
    (output_dir / "index.md").write_text("\n".join(lines) + "\n")
