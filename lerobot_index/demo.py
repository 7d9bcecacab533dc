"""`lerobot-index demo`: the main job on the embedded default data, as a list of resumable stages.

Scripted demonstrations -> convert -> train Stage 1 -> train Stage 2 -> eval -> report. Each stage writes
its record and a `.done` marker in its folder (`steps.py`), so a rerun skips what is finished. Two tracks:
`state` (the default: the policy reads proprioception and the cube's pose, nothing is rendered but the
recorded rollouts) and `pixels` (two 64² cameras beside them).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from lerobot_index.errors import UserError
from lerobot_index.steps import Step, git_commit, is_done, read_record, run_step
from lerobot_index.training import last_checkpoint, lerobot_train

logger = logging.getLogger(__name__)


@dataclass
class Stage:
    name: str
    run: Callable[[Path, Track], dict]
    """(stage_dir, track) -> summary dict."""


def _hand_intent_stage(stage_dir: Path, track: Track) -> dict:
    """Aperture and γ of both hand models along a closing sweep: the γ signal every later stage uses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from lerobot_index.intent import IntentBounds, get_hand_model, list_hand_models

    closure = np.linspace(-1.0, 1.0, 41 if track.quick else 201)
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


def _collect_stage(stage_dir: Path, track: Track) -> dict:
    """Scripted Lift demonstrations (GR-1 + FDH-6) into a robosuite demo.hdf5; resumable if interrupted."""
    from lerobot_index.experts.collect import collect

    out = stage_dir / "lift_fdh6.hdf5"
    return collect("Lift", "fdh6", episodes=track.demos, out=out, seed=0, workers=track.workers)


DEMO_REPO_ID = "local/index_demo_lift"
DEMO_IMAGE_SIZE = 64
"""Rendered camera size of the pixel track: the tiny backbone's input size (rendering costs the same at
64² and 128²; decoding and training do not)."""


@dataclass(frozen=True)
class Track:
    """What the demo's policy reads and how long it trains."""

    name: str
    cameras: bool
    """Two 64² cameras beside the state (pixel track), or none anywhere (state track: nothing rendered
    but the recorded videos)."""
    demos: int
    train_steps_stage1: int
    train_steps_stage2: int
    batch_size: int
    eval_episodes: int
    eval_episode_length: int | None = None
    train_flags: tuple[str, ...] = ()
    """lerobot-train flags of both stages beyond the dataset, the budget and the seed."""
    quick: bool = False
    """The minute-scale smoke version (`quick_version`)."""
    workers: int = 2
    """Processes collecting, converting and evaluating."""


STATE_TRAIN_FLAGS = (
    "--policy.lr=5e-4",
    "--policy.decoder_lr=5e-4",
    "--policy.scheduler_warmup_steps=200",
    # every LR follows a cosine to a tenth of itself over the stage's updates
    "--policy.scheduler_decay_steps={steps}",
    # DDIM-10 queries are ~7x cheaper than DDPM-100, and a decoder that predicts the clean chunk is the one
    # to sample in few steps (an ε decoder under DDIM-10 pre-closed the hand: benchmarks/README.md)
    "--policy.decoder_prediction_type=sample",
    "--policy.noise_scheduler=DDIM",
    "--policy.num_inference_steps=10",
    # Stage 2 samples the Stage-1 chunks without a gradient: 2.5x cheaper per update on a CPU
    "--policy.stage1_in_graph=false",
)
PIXEL_TRAIN_FLAGS = (
    "--policy.lr=5e-4",
    "--policy.backbone_lr=5e-4",
    "--policy.decoder_lr=5e-4",
    "--policy.scheduler_warmup_steps=100",
)

STATE = Track("state", False, 100, 2000, 1000, 64, 50, train_flags=STATE_TRAIN_FLAGS)
PIXELS = Track("pixels", True, 30, 1500, 1000, 32, 20, train_flags=PIXEL_TRAIN_FLAGS)


def quick_version(track: Track) -> Track:
    """The minute-scale smoke version of a track (what the tests run)."""
    return replace(
        track,
        demos=3,
        train_steps_stage1=4,
        train_steps_stage2=4,
        batch_size=4,
        eval_episodes=1,
        eval_episode_length=30,
        quick=True,
        workers=1,
    )


def demo_dataset_root(output_dir: Path) -> Path:
    return output_dir / "convert" / "dataset"


def _convert_stage(stage_dir: Path, track: Track) -> dict:
    """The collected demo.hdf5 -> LeRobotDataset v3 with γ (signed aperture: the scripted FDH-6 top pinch
    closes with the thumb under the palm, where the paper's d_v carries no timing; see README) and the
    cube's pose as `observation.environment_state`."""
    from lerobot_index.converters.convert import EXIT_OK, ConvertOptions, convert

    source = stage_dir.parent / "collect" / "lift_fdh6.hdf5"
    # the state track renders nothing; the pixel track the converter's default cameras
    no_cameras = {} if track.cameras else {"cameras": {}, "camera_fovy": {}}
    options = ConvertOptions(
        repo_id=DEMO_REPO_ID,
        root=demo_dataset_root(stage_dir.parent),
        image_size=DEMO_IMAGE_SIZE,
        # PNG frames, not videos: decoding two AV1 streams per sample takes the training's data loader
        # longer than the tiny model's update on two cores
        use_videos=False,
        environment_state="object",
        aperture="signed",
        workers=track.workers,
        resume=True,  # a rerun after an interruption continues it
        **no_cameras,
    )
    result = convert([source], options)
    if result.exit_code != EXIT_OK:
        raise RuntimeError(
            f"conversion of {source} did not complete (exit {result.exit_code}); see its report"
        )
    return {"episodes": result.episodes, "frames": result.frames, "root": str(result.root)}


def _train_flags(stage_dir: Path, track: Track, steps: int) -> list[str]:
    return [
        f"--dataset.repo_id={DEMO_REPO_ID}",
        f"--dataset.root={demo_dataset_root(stage_dir.parent)}",
        "--dataset.video_backend=pyav",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        f"--steps={steps}",
        f"--batch_size={track.batch_size}",
        f"--save_freq={max(steps // 3, 1)}",
        f"--log_freq={max(steps // 30, 1)}",
        # Samples are read in the training process: a loader worker and the 2-thread update share the two
        # cores and slow each other (benchmarks/README.md, delta_query)
        "--num_workers=0",
        "--seed=0",
        *(flag.format(steps=steps) for flag in track.train_flags),
    ]


def checkpoint(stage_dir: Path) -> Path:
    return last_checkpoint(stage_dir / "train")


def _train_stage1_stage(stage_dir: Path, track: Track) -> dict:
    """Tiny InDex Stage 1 (backbone + EEF–γ flow head) with lerobot-train."""
    steps = track.train_steps_stage1
    flags = ["--policy.type=index", "--policy.stage=1", *_train_flags(stage_dir, track, steps)]
    lerobot_train(stage_dir / "train", flags)
    return {"checkpoint": str(checkpoint(stage_dir)), "steps": steps}


def _train_stage2_stage(stage_dir: Path, track: Track) -> dict:
    """Stage 2 (diffusion hand decoder on the predicted Stage-1 chunks) from the Stage-1 checkpoint."""
    steps = track.train_steps_stage2
    stage1 = checkpoint(stage_dir.parent / "train_stage1")
    flags = [f"--policy.path={stage1}", "--policy.stage=2", *_train_flags(stage_dir, track, steps)]
    lerobot_train(stage_dir / "train", flags)
    return {"checkpoint": str(checkpoint(stage_dir)), "steps": steps}


def _eval_stage(stage_dir: Path, track: Track) -> dict:
    """The trained policy on robosuite Lift through LeRobot's rollout (unseen seeds 1000 on; the demos
    come from seeds 0 on), with the funnel record, a few videos and a rerun recording of the first
    episode (only those episodes are rendered)."""
    from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy

    summary = evaluate_policy(
        EvalSettings(
            policy_path=checkpoint(stage_dir.parent / "train_stage2"),
            output_dir=stage_dir,
            tasks=["Lift"],
            n_episodes=track.eval_episodes,
            episode_length=track.eval_episode_length,
            max_videos=4,
            max_recordings=1,
            workers=track.workers,  # one env + single-threaded policy per core; records as with one worker
        )
    )
    return {"Lift": summary["per_task"]["Lift"]}


def _report_stage(stage_dir: Path, track: Track) -> dict:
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


TRACKS = {"state": STATE, "pixels": PIXELS}


def run_demo(output_dir: Path, quick: bool = False, track_name: str = "state") -> int:
    track = TRACKS[track_name]
    track = quick_version(track) if quick else track
    output_dir.mkdir(parents=True, exist_ok=True)
    _check_same_track(output_dir, track)
    report: dict = {"quick": quick, "track": asdict(track), "stages": {}}
    commit = git_commit()
    for stage in STAGES:
        step = Step(stage.name, lambda stage_dir, stage=stage: {"summary": stage.run(stage_dir, track)})
        if is_done(output_dir, step):
            logger.info("stage %-12s already done (%s), skipped", stage.name, output_dir / stage.name)
            record, status = read_record(output_dir / stage.name), "done (cached)"
        else:
            logger.info("stage %-12s running ...", stage.name)
            record, status = run_step(output_dir, step, commit), "done"
        report["stages"][stage.name] = {
            "status": status,
            "seconds": record["wall_s"],
            "summary": record["summary"],
        }
    (output_dir / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    _write_markdown(output_dir, report)
    logger.info("report: %s", output_dir / "index.md")
    return 0


def _check_same_track(output_dir: Path, track: Track) -> None:
    """A rerun continues the run in `output_dir`: refuse one with another track or size, whose finished
    stages would be mixed with this one's."""
    path = output_dir / "track.json"
    wanted = json.loads(json.dumps(asdict(track)))  # as JSON gives it back: tuples become lists
    if path.is_file():
        recorded = json.loads(path.read_text())
        if recorded != wanted:
            raise UserError(
                f"{output_dir} holds a demo run of another configuration (track {recorded['name']!r}, "
                f"quick={recorded['quick']})",
                "--output-dir",
                "rerun with the same flags, or give another output directory",
            )
    else:
        path.write_text(json.dumps(wanted, indent=2) + "\n")


def _write_markdown(output_dir: Path, report: dict) -> None:
    lines = ["# lerobot-index demo report", ""]
    for name, info in report["stages"].items():
        lines.append(f"- **{name}**: {info['status']}")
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
