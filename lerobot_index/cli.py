"""`lerobot-index`: the project's command line (demo, annotate, hands, ...)."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from lerobot_index.cli_options import add_options, given_options, parse_key_values
from lerobot_index.envs.tasks import EVAL_SEED


def _parse_slice(text: str) -> tuple[int, int]:
    lo, hi = (int(x) for x in text.split(":"))
    return lo, hi


def _cmd_demo(args: argparse.Namespace) -> int:
    from lerobot_index.demo import run_demo

    return run_demo(Path(args.output_dir), quick=args.quick, track_name=args.track)


def _cmd_annotate(args: argparse.Namespace) -> int:
    from lerobot_index.converters.annotate import annotate_dataset
    from lerobot_index.intent import IntentBounds

    bounds = None
    if (args.d_min is None) != (args.d_max is None):
        raise SystemExit("give both --d-min and --d-max, or neither (calibrate from the data)")
    if args.d_min is not None:
        bounds = IntentBounds(args.d_min, args.d_max)
    result = annotate_dataset(
        repo_id=args.repo_id,
        root=args.root,
        output_dir=args.output_dir,
        output_repo_id=args.output_repo_id,
        hand=args.hand,
        hand_slice=_parse_slice(args.hand_slice),
        hand_units=args.hand_units,
        aperture=args.aperture,
        embodiment=args.embodiment,
        bounds=bounds,
        low_percentile=args.low_percentile,
        high_percentile=args.high_percentile,
    )
    print(json.dumps(result.calibration.to_dict()["bounds"], indent=2))
    print(f"annotated copy written to {result.root}")
    return 0


def _parse_cameras(text: str) -> dict[str, str]:
    if text.strip().lower() == "none":  # a state-only dataset: nothing is rendered
        return {}
    cameras = {}
    for item in text.split(","):
        role, sep, name = item.strip().partition("=")
        if not sep or not role or not name:
            raise argparse.ArgumentTypeError(f"{item!r} is not role=camera_name (e.g. global=agentview)")
        cameras[role] = name
    return cameras


def _parse_camera_fovy(text: str) -> dict[str, float | None]:
    fovy = {}
    for item in text.split(","):
        role, sep, value = item.strip().partition("=")
        try:
            fovy[role] = None if value.lower() == "none" else float(value)
        except ValueError:
            sep = ""
        if not sep or not role:
            raise argparse.ArgumentTypeError(f"{item!r} is not role=degrees or role=none (e.g. global=25)")
    return fovy


def _cmd_convert(args: argparse.Namespace) -> int:
    from lerobot_index.converters.convert import ConvertOptions, convert

    given = given_options(args, ConvertOptions)
    if given.get("cameras") == {}:  # a state-only dataset renders no camera, at any field of view
        given.setdefault("camera_fovy", {})
    result = convert(args.inputs, ConvertOptions(**given))
    return result.exit_code


def _named_dirs(items: list[str]) -> dict[str, Path]:
    """["NAME=FOLDER" or "FOLDER", ...] -> {name: folder} (a bare folder is named after itself)."""
    named = {}
    for item in items:
        name, sep, path = item.partition("=")
        named[name if sep else Path(item).name] = Path(path if sep else item)
    return named


def _cmd_contact_aligned(args: argparse.Namespace) -> int:
    from lerobot_index.analysis.contact_aligned import contact_aligned_report

    summaries = contact_aligned_report(_named_dirs(args.evals), Path(args.output_dir), args.window, args.hand)
    for name, s in summaries.items():
        print(f"{name}: {s['rollouts']} rollouts aligned, {s['without_contact']} without contact")
    print(f"written to {args.output_dir}/contact_aligned.png, contact_aligned.json")
    return 0


def _cmd_sweep_gamma(args: argparse.Namespace) -> int:
    from lerobot_index.analysis.sweep_gamma import sweep_gamma

    offsets = tuple(int(x) for x in args.offsets.split(","))
    results = sweep_gamma(
        Path(args.policy_path),
        Path(args.output_dir),
        tasks=[t.strip() for t in args.tasks.split(",") if t.strip()],
        n_episodes=args.n_episodes,
        offsets=offsets,
        seed=args.seed,
        episode_length=args.episode_length,
        hand=args.hand,
        workers=args.workers,
        device=args.device,
    )
    for task, by_offset in results["tasks"].items():
        rates = ", ".join(f"{k}: {100 * (v['SR_task'] or 0):.0f}%" for k, v in by_offset.items())
        print(f"{task}: {rates}")
    print(f"written to {args.output_dir}/sweep.json, sweep.png")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from lerobot_index.analysis.compare import resolve_config_path, run_compare

    output_dir = Path(args.output_dir or f"outputs/compare/{resolve_config_path(args.config).stem}")
    only = [name.strip() for name in args.runs.split(",")] if args.runs else None
    results_dir = Path(args.results_dir) if args.results_dir else None
    run_compare(args.config, output_dir, results_dir=results_dir, only=only)
    print((output_dir / "results.md").read_text())
    return 0


def _cmd_trajectories(args: argparse.Namespace) -> int:
    from lerobot_index.analysis.trajectories import trajectories

    summary = trajectories(
        Path(args.policy_path),
        Path(args.output_dir),
        args.task,
        args.n_rollouts,
        args.seed,
        args.episode_length,
    )
    print(f"{summary['rollouts']} rollouts from one initial state -> {args.output_dir}/trajectories.png")
    return 0


def _cmd_viz(args: argparse.Namespace) -> int:
    from lerobot_index.analysis.evaluate import record_policy_rollout
    from lerobot_index.analysis.viz import record_dataset_episode

    out = Path(args.output)
    if args.policy_path is not None:
        if args.repo_id is not None or args.root is not None:
            raise SystemExit("viz: give a dataset (--repo-id, --root) or a policy (--policy.path), not both")
        record = record_policy_rollout(
            Path(args.policy_path), out, args.task, args.seed, args.hand, args.episode_length, args.device
        )
        funnel = {k: v for k, v in record["funnel"].items() if k.startswith("first_")}
        print(f"{args.task} seed {args.seed}: {len(record['steps'])} steps, funnel {json.dumps(funnel)}")
    elif args.repo_id is None or args.root is None:
        raise SystemExit("viz: give --repo-id and --root (a dataset episode) or --policy.path (a rollout)")
    else:
        record_dataset_episode(args.repo_id, Path(args.root), args.episode, out)
    print(f"rerun recording written to {out}; open it with: rerun {out}")
    return 0


def _cmd_funnel(args: argparse.Namespace) -> int:
    from lerobot_index.analysis.funnel_report import funnel_report, markdown

    table = funnel_report(_named_dirs(args.evals), Path(args.output_dir))
    print(markdown(table))
    print(f"written to {args.output_dir}/funnel.md, funnel_table.json, funnel.png")
    return 0


def _cmd_placements(args: argparse.Namespace) -> int:
    from lerobot_index.analysis.placements import plot_placement_outcomes

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for task, counts in plot_placement_outcomes(Path(args.eval_dir), out).items():
        print(f"{task}: " + ", ".join(f"{name} {n}" for name, n in counts.items()))
    print(f"plot written to {out}")
    return 0


def _eval_env_overrides(args: argparse.Namespace) -> dict:
    overrides = {}
    if args.ready_hand:
        overrides["ready_hand"] = True
    if args.global_camera_fovy is not None:
        overrides["global_camera_fovy"] = args.global_camera_fovy
    return overrides


def _cmd_eval(args: argparse.Namespace) -> int:
    from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy

    given = given_options(args, EvalSettings)
    summary = evaluate_policy(EvalSettings(**given, env_overrides=_eval_env_overrides(args)))
    print(json.dumps({"per_task": summary["per_task"], "pooled": summary["pooled"]}, indent=2))
    return 0


def _cmd_collect(args: argparse.Namespace) -> int:
    from lerobot_index.experts.collect import collect

    summary = collect(
        args.task,
        args.hand,
        args.episodes,
        args.out,
        seed=args.seed,
        workers=args.workers,
        ready_hand=args.ready_hand,
    )
    print(json.dumps(summary, indent=2))
    return 0 if summary["demos"] >= args.episodes else 1


def _cmd_hands(args: argparse.Namespace) -> int:
    import numpy as np

    from lerobot_index.intent import get_hand_model, list_hand_models

    for name in list_hand_models():
        hand = get_hand_model(name)
        sweep = hand.aperture(
            hand.normalized_to_joints(np.array([[a] * 5 + [1.0] for a in (-1.0, 0.0, 1.0)]))
        )
        print(f"{name:8s} {hand.spec.robosuite_gripper:18s} joints {list(hand.joint_names)}")
        print(f"{'':8s} aperture open / half / closed: " + " / ".join(f"{1000 * d:.1f} mm" for d in sweep))
    return 0


def _cmd_presets(args: argparse.Namespace) -> int:
    from lerobot_index.policies_configs import preset_names, preset_path

    if args.path:  # one preset's path alone, for `--config_path=$(lerobot-index presets --path NAME)`
        try:
            print(preset_path(args.path))
        except KeyError as err:
            print(f"error: {err.args[0]}", file=sys.stderr)
            return 2
        return 0
    for name in preset_names():
        print(f"{name:28s} {preset_path(name)}")
    return 0


def _add_demo(sub) -> None:
    """`lerobot-index demo`."""
    demo = sub.add_parser("demo", help="the main job on the embedded default data (see README)")
    demo.add_argument("--output-dir", default="outputs/demo", help="report and intermediate results")
    demo.add_argument("--quick", action="store_true", help="minute-scale smoke version")
    demo.add_argument(
        "--track",
        choices=["state", "pixels"],
        default="state",
        help="what the policy reads: proprioception and the cube's pose (state), or two 64² cameras too",
    )
    demo.set_defaults(func=_cmd_demo)


def _add_annotate(sub) -> None:
    """`lerobot-index annotate`."""
    from lerobot_index.intent.bounds import DEFAULT_HIGH_PERCENTILE, DEFAULT_LOW_PERCENTILE

    ann = sub.add_parser(
        "annotate", help="add index.gamma / index.aperture to a LeRobotDataset (writes a copy)"
    )
    ann.add_argument("--repo-id", required=True, help="source dataset repo id")
    ann.add_argument("--root", required=True, help="source dataset folder (never modified)")
    ann.add_argument("--output-dir", required=True, help="folder of the annotated copy")
    ann.add_argument("--output-repo-id", default=None, help="repo id of the copy (default: <repo-id>_intent)")
    ann.add_argument("--hand", default="fdh6", help="hand model id (lerobot-index hands)")
    ann.add_argument("--hand-slice", default="6:12", help="where the 6 hand joints sit in `action`, lo:hi")
    ann.add_argument(
        "--hand-units", default="rad", choices=["rad", "normalized"], help="radians, or robosuite's [-1, 1]"
    )
    ann.add_argument(
        "--aperture",
        default="unsigned",
        choices=["unsigned", "signed"],
        help="paper's d_v, or signed (monotone)",
    )
    ann.add_argument(
        "--embodiment", default=None, help="embodiment id stored with the bounds (default: hand)"
    )
    ann.add_argument("--d-min", type=float, default=None, help="explicit grasp-pose aperture (m), all tasks")
    ann.add_argument("--d-max", type=float, default=None, help="explicit open aperture (m), all tasks")
    ann.add_argument("--low-percentile", type=float, default=DEFAULT_LOW_PERCENTILE, help="d_min percentile")
    ann.add_argument(
        "--high-percentile", type=float, default=DEFAULT_HIGH_PERCENTILE, help="d_max percentile"
    )
    ann.set_defaults(func=_cmd_annotate)


def _add_collect(sub) -> None:
    """`lerobot-index collect`."""
    col = sub.add_parser("collect", help="scripted expert demonstrations into a robosuite demo.hdf5")
    col.add_argument("--task", default="Lift", help="Lift, Stack, PickPlaceCan or NutAssemblyRound")
    col.add_argument("--hand", default="fdh6", help="fdh6 or inspire")
    col.add_argument("--episodes", type=int, default=50, help="successful demos wanted in the file")
    col.add_argument("--out", required=True, help="demo.hdf5 path; an existing file is appended to (resume)")
    col.add_argument("--seed", type=int, default=0, help="first episode seed")
    col.add_argument("--workers", type=int, default=1, help="parallel processes")
    col.add_argument(
        "--ready-hand",
        action="store_true",
        help="start episodes with the hand pre-shaped (evaluate with eval --ready-hand)",
    )
    col.set_defaults(func=_cmd_collect)


def _add_convert(sub) -> None:
    """`lerobot-index convert`."""
    from lerobot_index.converters.convert import ConvertOptions
    from lerobot_index.converters.sources import parse_episode_selection

    conv = sub.add_parser(
        "convert",
        help="robosuite / robomimic HDF5 demonstrations -> LeRobotDataset v3 with γ",
        description="Exit status: 0 all converted and verified, 2 something was skipped (see "
        "meta/index_conversion_report.json), 3 verification failed, 130 interrupted (rerun with --resume).",
    )
    conv.add_argument("inputs", nargs="+", help="HDF5 files, directories or globs")
    add_options(
        conv,
        ConvertOptions,
        skip=("progress",),
        parsers={
            "cameras": _parse_cameras,
            "camera_fovy": _parse_camera_fovy,
            "episodes": parse_episode_selection,
            "hand_action_slice": _parse_slice,
        },
        helps={
            "cameras": "role=camera pairs; robomimic reads obs/<camera>_image; none = no cameras (a "
            "state-only dataset, nothing rendered)",
            "camera_fovy": "role=degrees pairs: the vertical field of view each camera is rendered with "
            "(none = the camera's own; robosuite input); the defaults are the robosuite_dex env's",
            "episodes": "subset: '0,3,5' or '0:10' (positions over all inputs)",
            "hand_action_slice": "robomimic: 'lo:hi' of the hand in actions; none = by the action's size",
            "use_videos": "store camera frames as PNG in the parquet files: 7.5x the disk, but no video "
            "decoding when training (a small policy's CPU update is mostly decoding)",
        },
        flags={"use_videos": "--no-videos"},
    )
    conv.set_defaults(func=_cmd_convert)


def _add_eval(sub) -> None:
    """`lerobot-index eval`."""
    from lerobot_index.analysis.evaluate import EvalSettings

    ev = sub.add_parser("eval", help="evaluate a LeRobot policy checkpoint with the reach/grasp/task funnel")
    add_options(
        ev,
        EvalSettings,
        skip=("env_overrides", "same_initial_state", "skip_unread_renders", "torch_threads"),
        parsers={"policy_overrides": parse_key_values},
        helps={
            "policy_overrides": "policy config fields set on the loaded checkpoint, name=value,... (values "
            "read as JSON), e.g. noise_scheduler=DDPM,num_inference_steps=100"
        },
    )
    ev.add_argument(
        "--ready-hand",
        action="store_true",
        help="episodes start with the hand pre-shaped (for policies trained on collect --ready-hand demos)",
    )
    ev.add_argument(
        "--global-camera-fovy",
        type=float,
        default=None,
        help="vertical field of view (degrees) of the global camera, as `convert --camera-fovy` rendered it",
    )
    ev.set_defaults(func=_cmd_eval)


def _add_funnel(sub) -> None:
    """`lerobot-index funnel`."""
    fun = sub.add_parser("funnel", help="the paper's reach/grasp/task table from eval folders, with a plot")
    fun.add_argument("evals", nargs="+", help="`lerobot-index eval` output folders, optionally NAME=FOLDER")
    fun.add_argument("--output-dir", default="outputs/funnel")
    fun.set_defaults(func=_cmd_funnel)


def _add_placements(sub) -> None:
    """`lerobot-index placements`."""
    pl = sub.add_parser(
        "placements", help="each rollout's deepest funnel event at its object's initial position, as a plot"
    )
    pl.add_argument("eval_dir", help="a `lerobot-index eval` output folder (its episodes.json)")
    pl.add_argument("--out", default="outputs/placements.png")
    pl.set_defaults(func=_cmd_placements)


def _add_contact_aligned(sub) -> None:
    """`lerobot-index contact-aligned`."""
    ca = sub.add_parser(
        "contact-aligned", help="γ̂, closure and contacts aligned to first contact, with a plot"
    )
    ca.add_argument("evals", nargs="+", help="`lerobot-index eval` output folders, optionally NAME=FOLDER")
    ca.add_argument("--output-dir", default="outputs/contact_aligned")
    ca.add_argument("--window", type=int, default=60, help="control steps before and after first contact")
    ca.add_argument("--hand", default="fdh6")
    ca.set_defaults(func=_cmd_contact_aligned)


def _add_sweep_gamma(sub) -> None:
    """`lerobot-index sweep-gamma`."""
    sw = sub.add_parser("sweep-gamma", help="task success vs a shift of γ̂ (the paper's timing intervention)")
    sw.add_argument("--policy-path", required=True, help="an InDex pretrained_model/ folder")
    sw.add_argument("--tasks", default="Lift")
    sw.add_argument("--n-episodes", type=int, default=50, help="per task and offset (same seeds for all)")
    sw.add_argument("--offsets", default=",".join(str(k) for k in range(-12, 13, 3)))
    sw.add_argument("--seed", type=int, default=EVAL_SEED)
    sw.add_argument("--episode-length", type=int, default=None)
    sw.add_argument("--hand", default="fdh6", help="fdh6 or inspire")
    sw.add_argument("--workers", type=int, default=1, help="eval processes (same records as 1)")
    sw.add_argument("--device", default=None, help="cpu / cuda (default: cuda if available)")
    sw.add_argument("--output-dir", default="outputs/sweep_gamma")
    sw.set_defaults(func=_cmd_sweep_gamma)


def _add_compare(sub) -> None:
    """`lerobot-index compare`."""
    cmp = sub.add_parser(
        "compare",
        help="train and evaluate InDex, its ablations, ACT and Diffusion Policy on one dataset (resumable)",
        description="CONFIG: a JSON file, or the name of one in policies_configs/ (compare_default, "
        "compare_state, compare_tiny). Finished steps are skipped on a rerun; see README "
        "'Comparing InDex ...'.",
    )
    cmp.add_argument("config", help="e.g. compare_default or path/to/config.json")
    cmp.add_argument("--output-dir", default=None, help="default: outputs/compare/<config name>")
    cmp.add_argument(
        "--results-dir",
        default=None,
        help="a results store (e.g. benchmarks/results/compare_default): the records of finished steps "
        "(no data or checkpoints) are read from it and written to it, so that the comparison goes on from "
        "another machine or sitting",
    )
    cmp.add_argument(
        "--runs",
        default=None,
        help="comma-separated runs to train and evaluate now (default: all; the sweep comes with its run), "
        "with whatever they need",
    )
    cmp.set_defaults(func=_cmd_compare)


def _add_trajectories(sub) -> None:
    """`lerobot-index trajectories`."""
    tr = sub.add_parser(
        "trajectories", help="stochastic rollouts from one initial state: EEF paths, γ̂ by phase"
    )
    tr.add_argument("--policy-path", required=True)
    tr.add_argument("--task", default="Lift")
    tr.add_argument("--n-rollouts", type=int, default=50)
    tr.add_argument("--seed", type=int, default=EVAL_SEED, help="the env seed of the nominal initial state")
    tr.add_argument("--episode-length", type=int, default=None)
    tr.add_argument("--output-dir", default="outputs/trajectories")
    tr.set_defaults(func=_cmd_trajectories)


def _add_viz(sub) -> None:
    """`lerobot-index viz`."""
    viz = sub.add_parser(
        "viz",
        help="a rerun recording of a dataset episode or a policy rollout (cameras, EEF path, hand, γ, γ̂)",
        description="Dataset episode: --repo-id, --root, --episode. Policy rollout: --policy.path, --task, "
        "--seed (one `lerobot-index eval` episode; `eval --max-recordings N` records N of an evaluation).",
    )
    data = viz.add_argument_group("dataset episode")
    data.add_argument("--repo-id", default=None)
    data.add_argument("--root", default=None)
    data.add_argument("--episode", type=int, default=0)
    roll = viz.add_argument_group("policy rollout")
    roll.add_argument(
        "--policy.path", "--policy-path", dest="policy_path", default=None, help="pretrained_model/ folder"
    )
    roll.add_argument("--task", default="Lift", help="Lift, Stack, PickPlaceCan or NutAssemblyRound")
    roll.add_argument("--hand", default="fdh6", help="fdh6 or inspire")
    roll.add_argument("--seed", type=int, default=EVAL_SEED, help="env seed and policy noise seed")
    roll.add_argument("--episode-length", type=int, default=None, help="control steps (default: horizon)")
    roll.add_argument("--device", default=None, help="cpu / cuda (default: cuda if available)")
    viz.add_argument("--output", default="outputs/viz/episode.rrd")
    viz.set_defaults(func=_cmd_viz)


def _add_hands(sub) -> None:
    """`lerobot-index hands`."""
    hands = sub.add_parser("hands", help="list the hand models and their aperture at open / half / closed")
    hands.set_defaults(func=_cmd_hands)


def _add_presets(sub) -> None:
    """`lerobot-index presets`."""
    presets = sub.add_parser(
        "presets", help="the shipped training presets and their paths (for lerobot-train --config_path=...)"
    )
    presets.add_argument("--path", metavar="NAME", help="print only this preset's path")
    presets.set_defaults(func=_cmd_presets)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-index", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true")
    parser.add_argument("--debug", action="store_true", help="show the full traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_demo(sub)
    _add_annotate(sub)
    _add_collect(sub)
    _add_convert(sub)
    _add_eval(sub)
    _add_funnel(sub)
    _add_placements(sub)
    _add_contact_aligned(sub)
    _add_sweep_gamma(sub)
    _add_compare(sub)
    _add_trajectories(sub)
    _add_viz(sub)
    _add_hands(sub)
    _add_presets(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(message)s"
    )
    # basicConfig does nothing when an import (robosuite) has configured the root logger already: the
    # project's own progress lines (demo / compare stages) must still show.
    logging.getLogger("lerobot_index").setLevel(logging.DEBUG if args.verbose else logging.INFO)
    if not args.verbose:
        # robosuite warns on every env build that GR-1 has no "legs"/"base" for the BASIC controller config
        logging.getLogger("robosuite_logs").setLevel(logging.ERROR)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as err:
        if args.debug:
            raise
        print(f"error: {error_line(err)}", file=sys.stderr)
        return 1


USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, PermissionError, NotADirectoryError)
"""Errors that say what the user gave wrong (`UserError` is a ValueError): their message is the story."""


def error_line(err: Exception) -> str:
    """One line for an error: a user error's own message; anything else named by its type, with where the
    traceback is."""
    if isinstance(err, USER_ERRORS):
        if isinstance(err, OSError) and err.strerror and err.filename is not None:  # raised by the OS
            fix = "; give a folder you can write to" if isinstance(err, PermissionError) else ""
            return f"{err.strerror} ({err.filename}){fix}"
        return str(err)
    text = str(err).splitlines()[0] if str(err) else ""
    return f"{type(err).__name__}: {text} (rerun with --debug for the traceback)"


if __name__ == "__main__":
    sys.exit(main())
