"""`lerobot-index convert`: robosuite / robomimic HDF5 logs -> a LeRobotDataset v3 with γ.

    convert(["data/lift.hdf5"], ConvertOptions(repo_id="me/lift", root=Path("datasets/lift")))

Order of work: (1) open and check every input, one episode at a time (`Converter.plan`); (2) write each
episode as a finished part (`episode_job.py`, `writer.py`), in `tasks` datatrove shards on this machine or
on Slurm (`sharded.py`); (3) merge the parts
in source order, add γ exactly as `lerobot-index annotate` does (`annotate.py`: calibrated on the episodes
that were converted, and only on them; stored with the `index.gamma` feature), install the result in
`root`, write the dataset card and `meta/index_conversion_report.json`, and verify the result against the
sources.

What can go wrong and what happens: an input that is not a readable HDF5 demo file, or an episode that fails
a check, is reported (file, episode, field) and skipped; the rest is converted and the exit status is 2.
Ctrl-C finishes the parts written so far into a loadable dataset (exit 130); a hard kill loses only the
episode in flight; `resume=True` continues either, and the result equals an uninterrupted conversion. An
existing dataset at `root` is never overwritten or deleted.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import shutil
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import h5py
import numpy as np
from lerobot_index.converters.annotate import annotate_dataset
from lerobot_index.converters.episode_job import (
    PlannedEpisode,
    close_readers,
    reader_for,
    robosuite_available,
)
from lerobot_index.converters.problems import EpisodeError, Problem
from lerobot_index.converters.sharded import (
    DATATROVE_DIR,
    failed_file,
    part_dir,
    pending_jobs,
    run_local,
    submit_slurm,
)
from lerobot_index.converters.sources import ROBOSUITE, SourceFile, expand_inputs, open_source
from lerobot_index.converters.writer import (
    contract_features,
    install_dataset,
    merge_parts,
    part_done,
)
from tqdm import tqdm

from lerobot_index.envs.gym_env import DEFAULT_CAMERA_FOVY, DEFAULT_CAMERAS
from lerobot_index.errors import UserError, require
from lerobot_index.features import HAND_SLICE
from lerobot_index.intent import DEFAULT_HIGH_PERCENTILE, DEFAULT_LOW_PERCENTILE, get_hand_model
from lerobot_index.intent.bounds import check_percentiles

STAGING_DIR = ".index_convert"
REPORT_FILE = "meta/index_conversion_report.json"
EXIT_OK, EXIT_SKIPPED, EXIT_UNVERIFIED, EXIT_INTERRUPTED = 0, 2, 3, 130
EXECUTORS = ("local", "slurm")

logger = logging.getLogger(__name__)
os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 (LeRobot's default codec) prints its config per video


@dataclass
class ConvertOptions:
    repo_id: str
    """Dataset repo id (`user/name`), also the Hub target of `push_to_hub`."""
    root: Path
    """Output dataset directory; must not hold another dataset."""
    fps: int | None = None
    """Dataset fps; None = the recording's control rate. A different value is an error: each recorded
    state is one control step, so another fps would misstate time."""
    image_size: int = 128
    """Rendered camera size (robosuite input); robomimic images are kept at their stored size."""
    use_videos: bool = True
    """Cameras as AV1 videos (LeRobot's default, small); False = PNG frames inside the parquet files: 7.5x
    the disk, but a training sample (two 64² cameras) loads in 1.4 ms instead of 7.1 ms of video decoding
    (benchmarks/results/dataset_frames.json), which bounds a small model's training on a CPU."""
    cameras: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_CAMERAS))
    """Contract camera role -> camera name in the recording (robosuite camera / robomimic `<name>_image`)."""
    camera_fovy: dict[str, float | None] = field(default_factory=lambda: dict(DEFAULT_CAMERA_FOVY))
    """Contract camera role -> vertical field of view (degrees) to render it with; a missing role or None =
    the camera's own. The `robosuite_dex` env renders with the same defaults, so a policy trained on the
    result is evaluated on the frames it was trained on. robosuite recordings only (robomimic images are
    already rendered)."""
    environment_state: str | None = None
    """Also write `observation.environment_state` in this layout, recomputed from each recorded state:
    "object" = robosuite's `object-state` observable (the task objects' poses and their offsets to each
    gripper; its size differs per task; robomimic files: their stored `obs/object`), "task" = the 16
    task-agnostic values of `TASK_STATE_NAMES` (object pose, reach vector, goal, object-to-goal; the same on
    every task, so one dataset can mix tasks; robosuite recordings only). None: not written. Policies
    trained on it read the object pose instead of localising it from pixels."""
    hand: str | None = None
    """Hand model id; None = from the recording's gripper (FourierRightHand -> fdh6, InspireRightHand ->
    inspire)."""
    task_text: str | None = None
    """Language instruction for every episode; None = the task's instruction (or the env name)."""
    aperture: str = "unsigned"
    """Aperture kind γ is calibrated in: "unsigned" (the paper's d_v) or "signed" (see HandModel)."""
    gamma_low_percentile: float = DEFAULT_LOW_PERCENTILE
    """Percentile of each task's commanded apertures taken as d_min (γ = 1), the aperture the hand holds the
    object at. Raise it for demonstrations that command the hand past where the object stops the fingers
    while closing and then hold looser (PickPlaceCan's and NutAssemblyRound's experts): the overshoot then
    reads as γ = 1 and the hold does too."""
    gamma_high_percentile: float = DEFAULT_HIGH_PERCENTILE
    """Percentile of each task's commanded apertures taken as d_max (γ = 0), the open hand."""
    workers: int = 1
    """Shards converting at once: local processes (1 = in this process, one after another); slurm: the
    job array's limit of running tasks (1 = no limit)."""
    tasks: int | None = None
    """Shards the episodes are split into (datatrove tasks; each writes every `tasks`-th episode); None =
    `workers`. On Slurm, one array task each."""
    executor: str = "local"
    """Where the shards run: "local" (this machine) or "slurm" (a job array for the shards and one merge job
    after them, submitted with sbatch; the command returns once they are queued). datatrove's executors."""
    logs: Path | None = None
    """datatrove's task logs, completion records and job scripts; None = inside the staging folder (local,
    removed once complete) or `<root>.logs` beside the dataset (slurm: kept, jobs write there)."""
    slurm_partition: str | None = None
    """Slurm partition of the jobs (required with `--executor slurm`)."""
    slurm_time: str = "04:00:00"
    """Time limit of each Slurm task (HH:MM:SS)."""
    slurm_cpus_per_task: int = 1
    """CPUs per Slurm task (one episode renders and encodes on one core; more only for memory)."""
    slurm_mem_per_cpu_gb: int = 4
    """Memory per CPU of a Slurm task, GB."""
    slurm_env_command: str | None = None
    """Shell command that activates the Python environment in the job scripts; None = this one's virtual
    environment (`source <venv>/bin/activate`)."""
    resume: bool = False
    """Continue an interrupted conversion of the same inputs and options at `root`."""
    episodes: list[int] | None = None
    """0-based positions in the ordered list of all input episodes to convert; None = all."""
    hand_action_slice: tuple[int, int] | None = None
    """robomimic: where the hand input sits in `actions` (default: by action size, see robomimic_source)."""
    push_to_hub: bool = False
    """Upload the finished dataset to the Hub as `repo_id` (LeRobot's `push_to_hub`)."""
    private: bool = False
    """Upload as a private dataset repo."""
    branch: str | None = None
    """Hub branch to upload to; None = main."""
    progress: bool = True
    """Show progress bars."""

    @property
    def shards(self) -> int:
        return self.tasks or self.workers

    def __post_init__(self):
        """Refuse wrong settings before anything is read or written."""
        from lerobot_index.envs.tasks import ENVIRONMENT_STATE_LAYOUTS
        from lerobot_index.intent import list_hand_models
        from lerobot_index.intent.hand_models import APERTURE_KINDS

        self.root = Path(self.root)
        require(
            8 <= self.image_size <= 2048,
            f"image size {self.image_size} is not a camera size",
            "--image-size",
            "give 8-2048 pixels (the size the policy will be evaluated at)",
        )
        require(self.fps is None or self.fps > 0, f"fps {self.fps} must be positive", "--fps")
        require(self.workers >= 1, f"{self.workers} workers: at least 1", "--workers")
        require(self.tasks is None or self.tasks >= 1, f"{self.tasks} tasks: at least 1", "--tasks")
        require(
            self.executor in EXECUTORS,
            f"unknown executor {self.executor!r}",
            "--executor",
            f"one of {list(EXECUTORS)}",
        )
        if self.executor == "slurm":
            require(bool(self.slurm_partition), "--executor slurm needs a partition", "--slurm-partition")
            require(
                shutil.which("sbatch") is not None,
                "--executor slurm: no `sbatch` on PATH",
                fix="submit from a Slurm login node, or convert with --executor local",
            )
        require(self.slurm_cpus_per_task >= 1, "at least 1 CPU per task", "--slurm-cpus-per-task")
        require(self.slurm_mem_per_cpu_gb >= 1, "at least 1 GB per CPU", "--slurm-mem-per-cpu-gb")
        require(
            self.hand is None or self.hand in list_hand_models(),
            f"unknown hand {self.hand!r}",
            "--hand",
            f"one of {list_hand_models()}",
        )
        require(self.aperture in APERTURE_KINDS, f"unknown aperture {self.aperture!r}", "--aperture")
        check_percentiles(
            self.gamma_low_percentile,
            self.gamma_high_percentile,
            "--gamma-low-percentile / --gamma-high-percentile",
        )
        require(
            self.environment_state is None or self.environment_state in ENVIRONMENT_STATE_LAYOUTS,
            f"unknown environment-state layout {self.environment_state!r}",
            "--environment-state",
            f"one of {list(ENVIRONMENT_STATE_LAYOUTS)}",
        )
        require(
            self.episodes is None or (self.episodes and min(self.episodes) >= 0),
            f"episode selection {self.episodes} selects nothing",
            "--episodes",
            'give 0-based positions, e.g. "0,3,5" or "0:10"',
        )
        lo_hi = self.hand_action_slice
        require(
            lo_hi is None or (lo_hi[0] >= 0 and lo_hi[1] - lo_hi[0] == 6),
            f"hand action slice {lo_hi} must span the 6 hand inputs",
            "--hand-action-slice",
        )
        require("/" in self.repo_id, f"repo id {self.repo_id!r} is not user/name", "--repo-id")


@dataclass
class ConversionResult:
    root: Path
    episodes: int
    frames: int
    skipped: list[Problem]
    report: dict
    exit_code: int
    summary: str = ""
    """What was converted and skipped, as `lerobot-index convert` shows it."""


@dataclass
class _CheckedInputs:
    """What the checks of `Converter.plan` kept: the files and episodes to convert and what they agree on."""

    fps: int | None
    hand: str | None
    sources: list[SourceFile] = field(default_factory=list)
    episodes: list[PlannedEpisode] = field(default_factory=list)
    actions_from: dict[str, str] = field(default_factory=dict)
    """Input path -> how its EEF actions are obtained (commanded, or measured between observations)."""
    env_state_names: list[str] | None = None
    hand_moves: bool = False
    """Whether the commanded hand moves in any episode (γ needs a range to be calibrated on)."""


# ---- the conversion
class Converter:
    def __init__(self, inputs: list[str | Path], options: ConvertOptions):
        self.inputs = inputs
        self.opt = options
        self.root = Path(options.root).resolve()
        self.staging = self.root / STAGING_DIR
        self.problems: list[Problem] = []
        self.failed_logs: list[Path] = []
        """Logs of the datatrove tasks that did not finish (a local run)."""

    # (1) plan: open the inputs, check every file and episode, describe the dataset to write
    def plan(self) -> dict:
        sources = self._open_sources(expand_inputs(self.inputs))
        checked = self._check_sources(sources)
        close_readers()  # the shards build their own; free this process's simulators
        self._refuse_unconvertible(checked)
        return self._describe(checked)

    def _open_sources(self, paths: list[Path]) -> list[SourceFile]:
        """Each readable input once (an unreadable one, or a copy under another name, is reported)."""
        sources: list[SourceFile] = []
        seen: dict[str, Path] = {}
        for path in paths:
            source, problem = open_source(path)
            if problem:
                self.problems.append(problem)
            elif source.sha256 in seen:  # the same recording under another name: converted once
                reason = (
                    f"same content as {seen[source.sha256]} (sha256 {source.sha256[:16]}...): converted once"
                )
                self.problems.append(Problem(str(path), None, None, reason))
            else:
                seen[source.sha256] = path
                sources.append(source)
        return sources

    def _check_sources(self, sources: list[SourceFile]) -> _CheckedInputs:
        """Check each file (hand, rate, env) and each selected episode of it; what fails is reported and left
        out. Episode positions count every input episode, a skipped file's included (`--episodes`)."""
        checked = _CheckedInputs(fps=self.opt.fps, hand=self.opt.hand)
        first_positions = np.cumsum([0] + [len(s.demos) for s in sources])
        progress = tqdm(sources, desc="checking inputs", unit="file", disable=not self.opt.progress)
        for source, first in zip(progress, first_positions, strict=False):
            reader = self._file_reader(source, checked)
            if reader is not None:
                self._check_episodes(source, reader, int(first), checked)
        return checked

    def _file_reader(self, source: SourceFile, checked: _CheckedInputs):
        """The file's reader once the file passes its checks (and is kept in `checked`); None if it fails."""
        problem = self._check_file(source, checked.fps, checked.hand)
        if problem:
            self.problems.append(problem)
            return None
        file_hand = checked.hand or self._hand(source)
        opt = self.opt
        try:
            reader = reader_for(
                source.kind,
                source,
                file_hand,
                opt.cameras,
                opt.camera_fovy,
                opt.image_size,
                opt.hand_action_slice,
            )
        except EpisodeError as err:
            self.problems.append(Problem(str(source.path), None, err.field, err.reason))
            return None
        except Exception as err:  # robosuite / MuJoCo build errors have no common base class
            reason = f"robosuite could not build the recording's env ({type(err).__name__}: {err})"
            self.problems.append(Problem(str(source.path), None, "env_info", reason))
            return None
        checked.hand = file_hand
        checked.fps = checked.fps or self._fps(source)
        checked.sources.append(source)
        actions_from = getattr(reader, "actions_from", "commanded (recorded states replayed)")
        checked.actions_from[str(source.path)] = actions_from
        if source.kind != ROBOSUITE and "measured" in actions_from:
            logger.warning(
                "%s: EEF actions are measured pose changes between observations, not the commanded "
                "deltas (%s)",
                source.path,
                "the file keeps no simulator states"
                if robosuite_available()
                else "robosuite is not installed",
            )
        return reader

    def _check_episodes(self, source: SourceFile, reader, first: int, checked: _CheckedInputs) -> None:
        selected = set(self.opt.episodes) if self.opt.episodes is not None else None
        task = self._task(source)
        with h5py.File(source.path, "r") as f:
            for position, demo in enumerate(source.demos, first):
                if selected is not None and position not in selected:
                    continue
                try:
                    state, action, _ = self._checked_arrays(reader, source.kind, f["data"][demo])
                except EpisodeError as err:
                    self.problems.append(Problem(str(source.path), demo, err.field, err.reason))
                    continue
                checked.hand_moves = checked.hand_moves or bool(
                    np.ptp(action[:, HAND_SLICE], axis=0).max() > 0
                )
                checked.episodes.append(
                    PlannedEpisode(position, str(source.path), demo, source.kind, task, len(state))
                )
                if self.opt.environment_state and checked.env_state_names is None:
                    checked.env_state_names = self._env_state_names(
                        reader, f["data"][demo], self.opt.environment_state
                    )

    def _refuse_unconvertible(self, checked: _CheckedInputs) -> None:
        """Stop before anything is written when what passed the checks cannot make a dataset."""
        layout = self.opt.environment_state
        if layout and checked.episodes and checked.env_state_names is None:
            raise UserError(
                f"--environment-state {layout}: no episode has an environment state in this layout",
                fix="robomimic files without simulator states have only obs/object, and only in the 'object' "
                "layout: convert them with --environment-state object, or without it",
            )
        skipped = "".join(f"\n  skipped: {p}" for p in self.problems)
        require(
            bool(checked.episodes),
            f"nothing to convert into {self.root}",
            fix=f"mend or leave out these inputs, or select other --episodes:{skipped}",
        )
        require(
            checked.hand_moves,
            "the commanded hand never moves in any episode (actions, the hand's 6 targets), so γ has no "
            "range to be calibrated on",
            fix=f"convert demonstrations that grasp{skipped}",
        )

    def _describe(self, checked: _CheckedInputs) -> dict:
        """The plan kept in the staging folder: inputs, options, episodes and the dataset's features."""
        image_shapes = self._image_shapes(checked.sources, checked.episodes)
        hand = checked.hand
        return {
            "inputs": [
                {
                    "path": str(s.path),
                    "sha256": s.sha256,
                    "kind": s.kind,
                    "actions": checked.actions_from[str(s.path)],
                }
                for s in checked.sources
            ],
            "sources": {str(s.path): _source_dict(s) for s in checked.sources},
            "options": _options_fingerprint(self.opt),
            "fps": int(checked.fps),
            "hand": hand,
            "robot_type": self._embodiment(checked.sources[0], hand),
            "features": contract_features(
                get_hand_model(hand), image_shapes, self.opt.use_videos, checked.env_state_names
            ),
            "episodes": [asdict(e) for e in checked.episodes],
            "problems": [p.to_dict() for p in self.problems],
        }

    def _checked_arrays(self, reader, kind: str, demo: h5py.Group):
        if kind == ROBOSUITE:
            states, actions = reader.read_demo(demo)
            return (
                states,
                np.concatenate([np.zeros((len(actions), 6)), reader.hand_targets(actions)], 1),
                None,
            )
        if hasattr(reader, "checked_arrays"):  # a robomimic file replayed from its states
            states, action = reader.checked_arrays(demo)
            return states, action, None
        data = reader.read_demo(demo)
        return data["state"], data["action"], data["images"]

    def _check_file(self, source: SourceFile, fps: int | None, hand: str | None) -> Problem | None:
        from lerobot_index.converters.robosuite_replay import (
            GRIPPER_TO_HAND,
            is_robosuite_gripper,
            recorded_gripper,
            recording_fps,
        )

        gripper = recorded_gripper(source.env_kwargs)
        recorded_hand = GRIPPER_TO_HAND.get(gripper)
        hands = ", ".join(f"{g} -> {h}" for g, h in GRIPPER_TO_HAND.items())
        if self.opt.hand and is_robosuite_gripper(gripper) and recorded_hand != self.opt.hand:
            return Problem(
                str(source.path),
                None,
                "gripper_types",
                f"the recording's right gripper is {gripper}, not the {self.opt.hand} hand: leave the file "
                "out, or convert it with the --hand it was recorded with",
            )
        file_hand = self.opt.hand or recorded_hand
        if file_hand is None:
            return Problem(
                str(source.path),
                None,
                "gripper_types",
                f"right gripper {gripper or 'not named'} is not a hand InDex models ({hands}); pass --hand "
                "if it is one of them",
            )
        if hand is not None and file_hand != hand:
            return Problem(str(source.path), None, "gripper_types", f"hand {file_hand}, dataset is {hand}")
        rate = recording_fps(source.env_kwargs)
        if fps is not None and rate != fps:
            return Problem(
                str(source.path),
                None,
                "control_freq",
                f"recorded at {rate} Hz, dataset is {fps} fps (each step is one control step; convert "
                "files of another rate into their own dataset)",
            )
        return None

    def _hand(self, source: SourceFile) -> str:
        from lerobot_index.converters.robosuite_replay import hand_of

        return self.opt.hand or hand_of(source.env_kwargs)

    def _fps(self, source: SourceFile) -> int:
        from lerobot_index.converters.robosuite_replay import recording_fps

        return recording_fps(source.env_kwargs)

    def _task(self, source: SourceFile) -> str:
        from lerobot_index.envs.tasks import TASKS

        if self.opt.task_text:
            return self.opt.task_text
        return TASKS[source.env_name].instruction if source.env_name in TASKS else source.env_name

    @staticmethod
    def _embodiment(source: SourceFile, hand: str) -> str:
        robots = source.env_kwargs.get("robots", "robot")
        robot = robots[0] if isinstance(robots, list) else robots
        return f"{robot}_{hand}"

    def _image_shapes(self, sources: list[SourceFile], planned: list[PlannedEpisode]) -> dict:
        size = self.opt.image_size
        shapes = {role: (size, size, 3) for role in self.opt.cameras}
        robomimic = [e for e in planned if e.kind != ROBOSUITE]
        if robomimic:  # stored images keep their size: read it from the first episode
            with h5py.File(robomimic[0].file, "r") as f:
                obs = f["data"][robomimic[0].demo]["obs"]
                shapes = {
                    role: tuple(obs[f"{cam}_image"].shape[1:]) for role, cam in self.opt.cameras.items()
                }
        return shapes

    @staticmethod
    def _env_state_names(reader, demo: h5py.Group, layout: str) -> list[str] | None:
        """Names of the environment-state values, from the first episode that has them (None: this one has
        not; it is reported when it is converted, as is any whose size differs)."""
        try:
            return reader.object_state_names(demo, layout)
        except EpisodeError:
            return None

    # (2) parts
    def _jobs(self, plan: dict) -> list[dict]:
        jobs = []
        for ep in plan["episodes"]:
            jobs.append(
                {
                    "episode": ep,
                    "hand": plan["hand"],
                    "cameras": self.opt.cameras,
                    "camera_fovy": self.opt.camera_fovy,
                    "image_size": self.opt.image_size,
                    "hand_slice": self.opt.hand_action_slice,
                    "part_dir": str(self._part_dir(ep["index"])),
                    "repo_id": self.opt.repo_id,
                    "fps": plan["fps"],
                    "features": plan["features"],
                    "environment_state": self.opt.environment_state,
                    "robot_type": plan["robot_type"],
                }
            )
        return jobs

    def _part_dir(self, index: int) -> Path:
        return part_dir(self.staging, index)

    def logs_dir(self, plan: dict) -> Path:
        """datatrove's folder for this plan and shard count: a resume with another `--tasks` (other shares
        per task) or a new conversion at the same root never reads another run's completion records."""
        base = self.opt.logs or (
            self.staging / DATATROVE_DIR
            if self.opt.executor == "local"
            else self.root.with_name(f"{self.root.name}.logs")
        )
        digest = hashlib.sha256(json.dumps(plan, sort_keys=True).encode()).hexdigest()[:12]
        return Path(base).resolve() / f"plan_{digest}" / f"{self.opt.shards}_tasks"

    def write_jobs(self, plan: dict) -> list[dict]:
        """The jobs of every planned episode, kept where the shards read them."""
        jobs = self._jobs(plan)
        tmp = self.staging / "jobs.tmp"
        tmp.write_text(json.dumps(jobs))
        os.replace(tmp, self.staging / "jobs.json")
        return jobs

    def write_parts(self, plan: dict) -> bool:
        """Convert every episode without a finished part, in `shards` datatrove tasks on this machine;
        False if interrupted (Ctrl-C) or a task failed (its log is named in the summary)."""
        jobs = self.write_jobs(plan)
        with self._progress(plan):
            try:
                run = run_local(self.logs_dir(plan), self.staging, self.opt.shards, self.opt.workers)
            except KeyboardInterrupt:
                logger.warning("interrupted: finishing the episodes converted so far")
                return False
        self.failed_logs = run.failed_logs
        return run.complete and not pending_jobs(jobs, self.staging)

    def submit(self, plan: dict, started: float) -> dict:
        """Queue the shards and the finish step on Slurm; the job ids and log folder."""
        self.write_jobs(plan)
        inputs = [str(i) for i in self.inputs]
        return submit_slurm(self.logs_dir(plan), self.staging, inputs, self.opt, started)

    @contextlib.contextmanager
    def _progress(self, plan: dict):
        """One bar over all shards: frames of the episodes whose part (or failure) is written."""
        lengths = {e["index"]: e["length"] for e in plan["episodes"]}
        stop = threading.Event()

        def written() -> int:
            return sum(
                n
                for i, n in lengths.items()
                if part_done(self._part_dir(i)) is not None or failed_file(self.staging, i).exists()
            )

        def poll(bar) -> None:
            while not stop.wait(0.5):
                if (new := written() - bar.n) > 0:  # no redraw without progress (logs get one line each)
                    bar.update(new)

        bar = tqdm(
            total=sum(lengths.values()),
            initial=written(),
            unit="frame",
            desc="converting",
            disable=not self.opt.progress,
        )
        thread = threading.Thread(target=poll, args=(bar,), daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()
            bar.update(written() - bar.n)
            bar.close()

    # (3) merge, describe, verify
    def finish(self, plan: dict, complete: bool, started: float) -> ConversionResult:
        from lerobot_index.converters.card import write_card
        from lerobot_index.converters.verify import verify_dataset

        converted, failed = [], []
        for ep in plan["episodes"]:
            failed_path = failed_file(self.staging, ep["index"])
            if part_done(self._part_dir(ep["index"])) is not None:
                converted.append(ep)
            elif failed_path.exists():
                failed.append(Problem(**json.loads(failed_path.read_text())))
        problems = [Problem(**p) for p in plan["problems"]] + failed
        calibration = None
        if converted:
            merged, annotated = self.staging / "merged", self.staging / "annotated"
            merge_parts([self._part_dir(e["index"]) for e in converted], self.opt.repo_id, merged)
            shutil.rmtree(annotated, ignore_errors=True)  # an interrupted finish: redo it
            calibration = annotate_dataset(
                self.opt.repo_id,
                merged,
                annotated,
                output_repo_id=self.opt.repo_id,
                hand=plan["hand"],
                hand_units="rad",
                aperture=self.opt.aperture,
                low_percentile=self.opt.gamma_low_percentile,
                high_percentile=self.opt.gamma_high_percentile,
                embodiment=plan["robot_type"],
                progress=self.opt.progress,
                provenance={"sources": plan["inputs"]},
            ).calibration.to_dict()
            shutil.rmtree(merged)
            install_dataset(annotated, self.root, self.staging / "trash")
            verification = verify_dataset(self.root, self.opt.repo_id, [e["length"] for e in converted])
        else:
            verification = {"ok": False, "episodes": 0, "errors": ["no episode converted"]}
        frames = sum(e["length"] for e in converted)
        seconds = time.time() - started
        status = "complete" if complete else "interrupted"
        report = {
            "status": status,
            "repo_id": self.opt.repo_id,
            "inputs": plan["inputs"],
            "options": plan["options"],
            "fps": plan["fps"],
            "hand": plan["hand"],
            "converted": [
                {"dataset_episode": i, "file": e["file"], "episode": e["demo"], "frames": e["length"]}
                for i, e in enumerate(converted)
            ],
            "skipped": [p.to_dict() for p in problems],
            "not_yet_converted": len(plan["episodes"]) - len(converted) - len(failed),
            "verification": verification,
            "frames": frames,
            "seconds": round(seconds, 1),
            "versions": _versions(),
        }
        (self.root / "meta").mkdir(parents=True, exist_ok=True)
        (self.root / REPORT_FILE).write_text(json.dumps(report, indent=2) + "\n")
        if converted:
            write_card(self.root, self.opt.repo_id, report, calibration)
        if complete:
            shutil.rmtree(self.staging, ignore_errors=True)
        if complete and not problems and verification["ok"]:
            code = EXIT_OK
        elif not complete:
            code = EXIT_INTERRUPTED
        elif problems:
            code = EXIT_SKIPPED
        else:
            code = EXIT_UNVERIFIED
        summary = self._summary_text(converted, seconds, problems, verification, status)
        return ConversionResult(self.root, len(converted), frames, problems, report, code, summary)

    def submitted(self, jobs: dict, plan: dict) -> ConversionResult:
        """The result of queueing the conversion on Slurm: nothing converted yet, where to look."""
        frames = sum(e["length"] for e in plan["episodes"])
        summary = (
            f"submitted: {len(plan['episodes'])} episodes ({frames} frames) in {self.opt.shards} Slurm tasks "
            f"(job {jobs['shards']}), merged into {self.root} by job {jobs['merge']} once all succeed; logs "
            f"in {jobs['logs']}. Rerun this command with --resume afterwards: it shows the result, or "
            "reruns only what did not finish."
        )
        report = {"status": "submitted", "slurm": jobs, "skipped": [p.to_dict() for p in self.problems]}
        return ConversionResult(self.root, 0, 0, list(self.problems), report, EXIT_OK, summary)

    def _summary_text(self, converted, seconds, problems=None, verification=None, status="") -> str:
        problems = self.problems if problems is None else problems
        frames = sum(e["length"] for e in converted)
        lines = [
            f"{status or 'conversion'}: {len(converted)} episodes, {frames} frames -> {self.root}"
            + (f" in {seconds:.0f} s ({frames / max(seconds, 1e-9):.1f} frames/s)" if seconds else "")
        ]
        if problems:
            lines.append(f"skipped {len(problems)}:")
            lines += [f"  - {p}" for p in problems]
        if self.failed_logs:
            lines.append("tasks that failed (rerun with --resume to convert what they left):")
            lines += [f"  - {log}" for log in self.failed_logs]
        if verification is not None and not verification["ok"]:
            lines.append("verification FAILED:")
            lines += [f"  - {e}" for e in verification["errors"]]
        return "\n".join(lines)

    # ---- resume bookkeeping
    def check_root(self) -> dict | None:
        """The finished report if this exact conversion is already complete at root; raises when root holds
        something this conversion must not touch."""
        report_path = self.root / REPORT_FILE
        has_dataset = (self.root / "meta" / "info.json").exists()
        if self.staging.exists():
            if not self.opt.resume:
                raise FileExistsError(
                    f"{self.root} holds an interrupted conversion; rerun with --resume to continue it"
                )
            return None
        if has_dataset:
            report = json.loads(report_path.read_text()) if report_path.exists() else None
            if report and report.get("status") == "complete" and self.opt.resume:
                return report
            raise FileExistsError(
                f"{self.root} already holds a dataset; it is never overwritten: choose another --root"
            )
        return None

    def load_or_write_plan(self, plan: dict) -> dict:
        path = self.staging / "plan.json"
        if path.exists():
            old = json.loads(path.read_text())
            if old["inputs"] != plan["inputs"] or old["options"] != plan["options"]:
                raise ValueError(
                    f"--resume: inputs or options differ from the interrupted conversion at {self.root} "
                    f"(was {old['inputs']} {old['options']})"
                )
            return old  # the same episode list as before the interruption
        self.staging.mkdir(parents=True, exist_ok=True)
        (self.staging / "parts").mkdir(exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(plan, indent=1))
        os.replace(tmp, path)  # atomic: a kill leaves no half-written plan
        return plan


def convert(inputs: list[str | Path], options: ConvertOptions) -> ConversionResult:
    """Convert `inputs` (files, directories, globs) into the dataset at `options.root`."""
    started = time.time()
    converter = Converter(inputs, options)
    with root_lock(converter.root):
        finished = converter.check_root()
        if finished is not None:
            summary = f"{converter.root}: already converted ({len(finished['converted'])} episodes)"
            logger.info(summary)
            code = EXIT_SKIPPED if finished["skipped"] else EXIT_OK
            skipped = [Problem(**p) for p in finished["skipped"]]
            return ConversionResult(
                converter.root,
                len(finished["converted"]),
                finished["frames"],
                skipped,
                finished,
                code,
                summary,
            )
        try:
            plan = converter.load_or_write_plan(converter.plan())
            if options.executor == "slurm":
                return converter.submitted(converter.submit(plan, started), plan)
            complete = converter.write_parts(plan)
        finally:
            close_readers()
        result = converter.finish(plan, complete, started)
    logger.info(result.summary)
    if options.push_to_hub and complete:
        push(result.root, options)
    return result


_LOCKED_ROOTS: set[Path] = set()
"""Roots this process is converting into: POSIX locks do not exclude their own process."""


@contextlib.contextmanager
def root_lock(root: Path):
    """One conversion at a time writes into `root`: an advisory lock on a file beside it. The OS releases it
    when the process ends however it ends, so a killed or failed run never blocks the next one. A POSIX
    record lock (`lockf`), not `flock`: child processes (datatrove's manager, workers) do not inherit it, so
    one that outlives a killed conversion does not hold the root."""
    import fcntl

    root = root.resolve()
    root.parent.mkdir(parents=True, exist_ok=True)
    path = root.parent / f".{root.name}.index_convert.lock"

    def refuse(holder: str):
        return UserError(
            f"another conversion is writing to {root}",
            f"process {holder or '?'}, lock {path}",
            "wait for it to finish, or convert into another --root",
        )

    if root in _LOCKED_ROOTS:
        raise refuse(str(os.getpid()))
    with open(path, "a+") as handle:
        try:
            fcntl.lockf(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except (BlockingIOError, PermissionError):
            handle.seek(0)
            raise refuse(handle.read().strip()) from None
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        _LOCKED_ROOTS.add(root)
        try:
            yield
        finally:
            _LOCKED_ROOTS.discard(root)
            path.unlink(missing_ok=True)
            fcntl.lockf(handle, fcntl.LOCK_UN)


def push(root: Path, options: ConvertOptions) -> None:
    """Upload the dataset with the Hub's large-folder upload: parallel and resumable (run again, it goes on
    where it stopped; its progress is kept in `root/.cache/huggingface`). The card is the README.md written
    with the dataset; the codebase-version tag is set as LeRobot's `push_to_hub` sets it, so LeRobot loads
    the dataset from the Hub at this version."""
    from huggingface_hub import HfApi
    from huggingface_hub.errors import RevisionNotFoundError
    from lerobot.datasets.dataset_metadata import CODEBASE_VERSION

    api = HfApi()
    repo = {"repo_id": options.repo_id, "repo_type": "dataset"}
    api.create_repo(**repo, private=options.private, exist_ok=True)
    if options.branch:
        api.create_branch(**repo, branch=options.branch, exist_ok=True)
    api.upload_large_folder(
        **repo,
        folder_path=root,
        revision=options.branch,
        private=options.private,
        ignore_patterns=[f"{STAGING_DIR}/**", "images/**"],
    )
    with contextlib.suppress(RevisionNotFoundError):
        api.delete_tag(**repo, tag=CODEBASE_VERSION)
    api.create_tag(**repo, tag=CODEBASE_VERSION, revision=options.branch)


def _source_dict(source: SourceFile) -> dict:
    return {
        "path": str(source.path),
        "kind": source.kind,
        "env_name": source.env_name,
        "env_kwargs": source.env_kwargs,
        "demos": source.demos,
        "sha256": source.sha256,
        "attrs": source.attrs,
    }


def _options_fingerprint(opt: ConvertOptions) -> dict:
    """The options that shape the data (progress, workers and hub flags do not)."""
    return {
        "repo_id": opt.repo_id,
        "fps": opt.fps,
        "image_size": opt.image_size,
        "use_videos": opt.use_videos,
        "cameras": opt.cameras,
        "camera_fovy": opt.camera_fovy,
        "environment_state": opt.environment_state,
        "hand": opt.hand,
        "task_text": opt.task_text,
        "aperture": opt.aperture,
        "episodes": opt.episodes,
        "hand_action_slice": list(opt.hand_action_slice) if opt.hand_action_slice else None,
    }


def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for dist in ("lerobot_policy_index", "lerobot", "robosuite", "mujoco", "h5py", "numpy"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = None
    return out
