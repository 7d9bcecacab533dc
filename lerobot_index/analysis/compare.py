"""`lerobot-index compare CONFIG`: InDex, its ablations and LeRobot's ACT / Diffusion Policy on one dataset.

Every run trains with `lerobot-train` from its `policies_configs/` preset on the same converted scripted
dataset (all tasks in one LeRobotDataset, each frame carrying its task's instruction: one policy over all
tasks, as the paper trains), with the same seed and batch size, and is evaluated with `lerobot-index eval`
on the same episode seeds of every task. Two-stage InDex variants start Stage 2 from a Stage-1 checkpoint
(`--policy.stage1_checkpoint`); the decoder ablations (`hand_decoder=mlp`, `vision_only`) reuse the full
model's Stage 1 (`stage1_from`), as they differ from it only in the decoder.

Output layout (OUT = --output-dir):

    OUT/data/collect_<task>/   scripted demo.hdf5 per task        (each step folder: .done + run.json)
    OUT/data/convert/          the LeRobotDataset (dataset/)
    OUT/runs/<run>/train_stage1/, train_stage2/, eval/
    OUT/sweep_gamma/           the γ̂ timing sweep of the full model
    OUT/results.md, results.json, funnel.png

Each step is skipped when its `.done` marker exists; an interrupted training resumes from its last
checkpoint (LeRobot's `--resume`), any other interrupted step is redone from scratch. With a results store
(`ResultsStore`, `--results-dir`) the markers and records of finished steps also come from another machine,
and a recorded step is redone only when a step still to run needs its data or checkpoint (`Comparison.plan`).
`run.json` holds the exact commands, the resolved configuration, the git commit, start / end time and wall
seconds.
"""

from __future__ import annotations

import gzip
import json
import logging
import os
import platform
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from functools import partial
from pathlib import Path

from lerobot_index.envs.tasks import check_environment_state
from lerobot_index.policies_configs import preset_path
from lerobot_index.training import last_checkpoint, lerobot_train, run_tool

logger = logging.getLogger(__name__)

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
"""The clone's top folder when run from one (git provenance); site-packages otherwise."""
REPO_ID = "local/index_compare"


@dataclass
class TaskData:
    task: str
    demos: int
    """Successful scripted demonstrations collected for this task."""
    seed: int = 0
    """First collection seed (seeds seed, seed+1, ... are attempted until `demos` succeed)."""


@dataclass
class RunSpec:
    label: str
    """Row name in the results table."""
    stage1: str | None = None
    """Preset (policies_configs/<name>.json) of the first (or only) training stage."""
    stage2: str | None = None
    """Preset of Stage 2 (two-stage InDex variants), started from a Stage-1 checkpoint."""
    stage1_from: str | None = None
    """Instead of `stage1`: Stage 2 starts from the Stage-1 checkpoint of this earlier run."""
    steps_stage1: int | None = None
    """Updates of the first stage; None = the config's (`steps_single` for a one-stage run)."""
    steps_stage2: int | None = None
    overrides: dict = field(default_factory=dict)
    """Policy fields for every stage of this run (`--policy.<key>=<value>`)."""

    @property
    def single_stage(self) -> bool:
        return self.stage2 is None


@dataclass
class CompareConfig:
    tasks: list[TaskData]
    runs: dict[str, RunSpec]
    """Folder name -> run; trained and evaluated in this order."""
    hand: str = "fdh6"
    image_size: int = 64
    """Rendered camera size of the dataset and the eval env (the policies' own resizes are overrides)."""
    aperture: str = "signed"
    """Aperture γ is calibrated in (see `lerobot-index convert`)."""
    use_videos: bool = True
    """Cameras stored as AV1 videos (LeRobot's default); False = PNG frames: 7.5x the disk, but a 64² sample
    loads ~5x faster, and video decoding is most of a small policy's CPU update."""
    environment_state: str | None = None
    """Convert with `observation.environment_state` in this layout, which every run then reads (ACT and
    Diffusion Policy natively, InDex's tiny backbone as a context token) and the eval env gives: "task" =
    the 16 task-agnostic values (object pose, reach, goal; the same on every task, so one dataset holds
    several tasks), "object" = robosuite's `object-state` (single-task configurations only: its size differs
    per task). None: cameras and proprioception only, as the paper."""
    device: str = "cpu"
    """Training and eval device: the GPU scale knob (`cuda`), with the steps, batch and workers."""
    seed: int = 0
    """Training seed of every run."""
    steps_stage1: int = 1500
    steps_stage2: int = 1000
    steps_single: int | None = None
    """Updates of one-stage runs; None = steps_stage1 + steps_stage2 (as many as a two-stage run)."""
    batch_size: int = 32
    num_workers: int = 0
    """lerobot-train data-loader workers (0: read in the training process, fastest on a 2-core CPU)."""
    checkpoints: int = 2
    """Checkpoints saved per training stage (the last one is what resumes and what is evaluated)."""
    eval_episodes: int = 50
    """Per task; episode i of every task uses seed eval_seed + i, for every run."""
    eval_seed: int = 1000
    eval_episode_length: int | None = None
    eval_workers: int = 2
    max_videos: int = 0
    collect_workers: int = 1
    convert_workers: int = 1
    policy_overrides: dict[str, dict] = field(default_factory=dict)
    """Policy type ("index", "act", "diffusion") -> fields set on every run of that type."""
    sweep_run: str | None = None
    """Run whose checkpoint gets the γ̂ timing sweep (None: no sweep)."""
    sweep_offsets: list[int] = field(default_factory=lambda: list(range(-12, 13, 3)))
    sweep_episodes: int | None = None
    """Per task and offset; None = eval_episodes."""
    sweep_tasks: list[str] | None = None
    """Tasks of the sweep (a subset of `tasks`); None = every task. A timing sweep says something only
    where the full model succeeds at zero shift."""
    description: str = ""

    @classmethod
    def from_dict(cls, data: dict) -> CompareConfig:
        data = dict(data)
        data["tasks"] = [TaskData(**t) for t in data["tasks"]]
        data["runs"] = {name: RunSpec(**spec) for name, spec in data["runs"].items()}
        config = cls(**data)
        config.validate()
        return config

    @classmethod
    def load(cls, path: str | Path) -> CompareConfig:
        return cls.from_dict(json.loads(resolve_config_path(path).read_text()))

    def validate(self) -> None:
        seen_stage1 = set()
        for name, run in self.runs.items():
            if (run.stage1 is None) == (run.stage1_from is None):
                raise ValueError(f"run {name!r}: give exactly one of stage1 (a preset) and stage1_from")
            if run.stage1_from is not None and run.stage1_from not in seen_stage1:
                raise ValueError(
                    f"run {name!r}: stage1_from={run.stage1_from!r} must name an earlier run with a stage1"
                )
            if run.stage1_from is not None and run.stage2 is None:
                raise ValueError(f"run {name!r}: stage1_from needs a stage2 preset")
            for preset in (run.stage1, run.stage2):
                if preset is not None:
                    try:
                        preset_path(preset)
                    except KeyError as missing:
                        raise ValueError(f"run {name!r}: {missing.args[0]}") from None
            if run.stage1 is not None and run.stage2 is not None:
                seen_stage1.add(name)
        if self.sweep_run is not None and self.sweep_run not in self.runs:
            raise ValueError(f"sweep_run={self.sweep_run!r} is not one of the runs")
        unknown = sorted(set(self.sweep_tasks or []) - {t.task for t in self.tasks})
        if unknown:
            raise ValueError(f"sweep_tasks {unknown} are not among the configuration's tasks")
        if len({t.task for t in self.tasks}) != len(self.tasks):
            raise ValueError("each task may appear once in `tasks`")
        if self.environment_state is not None:
            check_environment_state(self.environment_state)
        if self.environment_state == "object" and len(self.tasks) > 1:
            raise ValueError(
                'environment_state="object" differs in size per task, and one dataset holds one size: use '
                '"task" (the same 16 values on every task) for a configuration of several tasks'
            )

    def stage_steps(self, run: RunSpec, stage: int) -> int:
        if stage == 2:
            return run.steps_stage2 or self.steps_stage2
        if run.steps_stage1:
            return run.steps_stage1
        if run.single_stage:
            return self.steps_single or self.steps_stage1 + self.steps_stage2
        return self.steps_stage1

    @property
    def task_names(self) -> list[str]:
        return [t.task for t in self.tasks]


def resolve_config_path(path: str | Path) -> Path:
    """A file, or the name of one in policies_configs/ (`compare_default`)."""
    path = Path(path)
    if path.is_file():
        return path
    try:
        return preset_path(path.name)
    except KeyError as missing:
        raise FileNotFoundError(f"no compare configuration {path}: {missing.args[0]}") from None


def preset_type(name: str) -> str:
    return json.loads(preset_path(name).read_text())["policy"]["type"]


def _flag_value(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    return "null" if value is None else str(value)


def git_commit() -> dict:
    """The commit and dirtiness of the package's checkout (None where it is not a git checkout)."""

    def git(*args: str) -> str | None:
        try:
            return subprocess.run(
                ["git", "-C", str(PACKAGE_ROOT), *args], capture_output=True, text=True, check=True
            ).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return None

    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": git("rev-parse", "HEAD"), "dirty": bool(status) if status is not None else None}


def machine() -> dict:
    import torch

    return {
        "host": platform.node(),
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
        "python": platform.python_version(),
        "torch": torch.__version__,
    }


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


@dataclass
class Step:
    folder: str
    """Relative to OUT; holds `.done` and `run.json`."""
    run: Callable[[Path], dict]
    """step dir -> {"commands": [...], "config": ..., "summary": ...}."""
    needs: tuple[str, ...] = ()
    """Folders of the steps whose outputs this one reads (the dataset, a checkpoint)."""
    present: Callable[[], bool] = lambda: True
    """Whether this step's outputs are still on disk: a finished step recorded elsewhere (a results store)
    has only its records here, and is redone only if a step that needs its outputs has to run."""


class Comparison:
    def __init__(
        self,
        config: CompareConfig,
        output_dir: Path,
        config_file: Path | None = None,
        results_dir: Path | None = None,
    ):
        self.config = config
        self.out = Path(output_dir)
        self.config_file = config_file
        self.store = ResultsStore(results_dir) if results_dir is not None else None
        self.commit = git_commit()

    # --- paths ---------------------------------------------------------------------------------------
    @property
    def dataset_root(self) -> Path:
        return self.out / "data" / "convert" / "dataset"

    def demo_file(self, task: TaskData) -> Path:
        return self.out / "data" / f"collect_{task.task}" / f"{task.task}_{self.config.hand}.hdf5"

    def run_dir(self, name: str) -> Path:
        return self.out / "runs" / name

    def policy_checkpoint(self, name: str) -> Path:
        """What is evaluated: the last training stage's last checkpoint."""
        return last_checkpoint(self.out / self.last_stage(name) / "train")

    def stage1_checkpoint(self, name: str) -> Path:
        run = self.config.runs[name]
        return last_checkpoint(self.run_dir(run.stage1_from or name) / "train_stage1" / "train")

    # --- the plan ------------------------------------------------------------------------------------
    def steps(self) -> list[Step]:
        c = self.config
        collects = tuple(f"data/collect_{t.task}" for t in c.tasks)
        steps = [
            Step(folder, lambda d, t=t: self._collect(t), present=lambda t=t: self.demo_file(t).is_file())
            for folder, t in zip(collects, c.tasks, strict=True)
        ]
        steps.append(
            Step(
                "data/convert",
                lambda d: self._convert(),
                needs=collects,
                present=lambda: (self.dataset_root / "meta" / "info.json").is_file(),
            )
        )
        for name, run in c.runs.items():
            if run.stage1 is not None:
                steps.append(
                    Step(
                        f"runs/{name}/train_stage1",
                        lambda d, n=name: self._train(n, 1, d),
                        needs=("data/convert",),
                        present=partial(self.stage_trained, name, 1),
                    )
                )
            if run.stage2 is not None:
                steps.append(
                    Step(
                        f"runs/{name}/train_stage2",
                        lambda d, n=name: self._train(n, 2, d),
                        needs=("data/convert", f"runs/{run.stage1_from or name}/train_stage1"),
                        present=partial(self.stage_trained, name, 2),
                    )
                )
            steps.append(
                Step(f"runs/{name}/eval", lambda d, n=name: self._eval(n, d), needs=(self.last_stage(name),))
            )
        if c.sweep_run is not None:
            steps.append(Step("sweep_gamma", self._sweep, needs=(self.last_stage(c.sweep_run),)))
        return steps

    def stage_trained(self, name: str, stage: int) -> bool:
        """Whether this machine holds the finished checkpoint of a run's stage (a half-trained copy of a stage
        recorded finished in a results store is not)."""
        from lerobot.common.train_utils import get_step_identifier

        model = last_checkpoint(self.run_dir(name) / f"train_stage{stage}" / "train")
        steps = self.config.stage_steps(self.config.runs[name], stage)
        return model.is_dir() and model.parent.resolve().name == get_step_identifier(steps, steps)

    def last_stage(self, name: str) -> str:
        stage = "train_stage1" if self.config.runs[name].single_stage else "train_stage2"
        return f"runs/{name}/{stage}"

    def is_done(self, step: Step) -> bool:
        return (self.out / step.folder / ".done").is_file()

    def plan(self, only: list[str] | None = None) -> tuple[list[Step], list[Step]]:
        """(the selected steps, the ones of them to run) in execution order. `only`: these runs (and the
        sweep if its run is among them) instead of every run. A step runs when it is not done, or when a
        step that runs needs outputs of it that are not on disk (a step recorded in a results store)."""
        steps = self.steps()
        unknown = sorted(set(only or []) - set(self.config.runs))
        if unknown:
            raise ValueError(
                f"--runs: {unknown} are not runs of this configuration ({sorted(self.config.runs)})"
            )
        by_folder = {s.folder: s for s in steps}
        if only is None:
            targets = [s for s in steps if s.folder.startswith(("runs/", "sweep_gamma"))]
        else:
            targets = [s for s in steps if s.folder.split("/")[:2] in (["runs", n] for n in only)]
            if self.config.sweep_run in only:
                targets.append(by_folder["sweep_gamma"])
        pending = {s.folder for s in targets if not self.is_done(s)}
        queue = list(pending)
        while queue:
            for need in by_folder[queue.pop()].needs:
                needed = by_folder[need]
                if need not in pending and not (self.is_done(needed) and needed.present()):
                    pending.add(need)
                    queue.append(need)
        selected = {s.folder for s in targets} | pending
        return [s for s in steps if s.folder in selected], [s for s in steps if s.folder in pending]

    @property
    def config_text(self) -> str:
        """The configuration as recorded in OUT/config.json (and in a results store)."""
        return json.dumps(asdict(self.config), indent=2) + "\n"

    def import_store(self) -> None:
        """Take the records of the steps the results store has finished and this output folder has not."""
        if self.store is None:
            return
        self.store.check_config(self.config_text)
        imported = self.store.import_records(self.out, [s.folder for s in self.steps()])
        if imported:
            logger.info("from the results store %s: %d finished steps", self.store.root, len(imported))

    def run(self, only: list[str] | None = None) -> dict:
        self.out.mkdir(parents=True, exist_ok=True)
        as_run = self.out / "config.json"
        text = self.config_text
        if as_run.is_file() and as_run.read_text() != text:
            logger.warning(
                "%s differs from this configuration: finished steps are kept as they are (delete a step's "
                "folder to redo it with the new settings)",
                as_run,
            )
        as_run.write_text(text)
        self.import_store()
        steps, to_run = self.plan(only)
        run_now = {s.folder for s in to_run}
        start = time.perf_counter()
        for index, step in enumerate(steps, 1):
            folder = self.out / step.folder
            elapsed = _hms(time.perf_counter() - start)
            if step.folder not in run_now:
                logger.info(
                    "[%d/%d] %-36s done before, skipped (elapsed %s)", index, len(steps), step.folder, elapsed
                )
                continue
            logger.info("[%d/%d] %-36s running ... (elapsed %s)", index, len(steps), step.folder, elapsed)
            recorded = _read_record(folder) if self.is_done(step) else None
            (folder / ".done").unlink(missing_ok=True)
            self._run_step(step, folder)
            record = _read_record(folder)
            self._check_reproduced(step, recorded, record)
            if self.store is not None:
                self.store.export(self.out, step.folder)
            logger.info(
                "[%d/%d] %-36s finished in %s", index, len(steps), step.folder, _hms(record["wall_s"])
            )
        results = self.report()
        if self.store is not None:
            self.store.export_results(self.out)
        logger.info(
            "compare: %d steps in %s; results in %s",
            len(steps),
            _hms(time.perf_counter() - start),
            self.out / "results.md",
        )
        return results

    @staticmethod
    def _check_reproduced(step: Step, recorded: dict | None, rebuilt: dict) -> None:
        """A data step redone because its outputs were gone must rebuild what the recorded runs used."""
        if recorded is None or step.folder != "data/convert":
            return
        before = recorded.get("summary", {}).get("fingerprint")
        after = rebuilt["summary"]["fingerprint"]
        if before is not None and before != after:
            raise RuntimeError(
                f"the dataset rebuilt in {step.folder} differs from the one the recorded runs trained on "
                f"(action fingerprint {after} vs {before}): the experts or the converter changed since, or "
                "this machine's CPU differs from the one that collected it (MuJoCo is bit-exact on one CPU "
                "type, not across them); start a fresh results store to compare on the new data"
            )

    def _run_step(self, step: Step, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        record = {"step": step.folder, "git": self.commit, "started": _now()}
        (folder / "run.json").write_text(json.dumps({**record, "status": "running"}, indent=2) + "\n")
        t0 = time.perf_counter()
        result = step.run(folder)
        record.update(result, ended=_now(), wall_s=round(time.perf_counter() - t0, 2), status="done")
        (folder / "run.json").write_text(json.dumps(record, indent=2) + "\n")
        (folder / ".done").write_text(
            json.dumps({"wall_s": record["wall_s"], "ended": record["ended"]}) + "\n"
        )

    # --- steps ---------------------------------------------------------------------------------------
    def _collect(self, task: TaskData) -> dict:
        from lerobot_index.experts.collect import collect

        c = self.config
        summary = collect(
            task.task, c.hand, task.demos, self.demo_file(task), seed=task.seed, workers=c.collect_workers
        )
        if summary["demos"] < task.demos:
            raise RuntimeError(f"collect {task.task}: {summary['demos']} of {task.demos} demos succeeded")
        call = f"collect({task.task!r}, {c.hand!r}, episodes={task.demos}, seed={task.seed})"
        return {"commands": [call], "config": asdict(task), "summary": summary}

    def _convert(self) -> dict:
        from lerobot_index.converters.convert import EXIT_OK, ConvertOptions, convert

        c = self.config
        sources = [self.demo_file(t) for t in c.tasks]
        options = ConvertOptions(
            repo_id=REPO_ID,
            root=self.dataset_root,
            image_size=c.image_size,
            use_videos=c.use_videos,
            aperture=c.aperture,
            environment_state=c.environment_state,
            workers=c.convert_workers,
            resume=True,
        )
        result = convert(sources, options)
        if result.exit_code != EXIT_OK:
            raise RuntimeError(f"conversion did not complete (exit {result.exit_code}); see its report")
        config = {k: str(v) if isinstance(v, Path) else v for k, v in asdict(options).items()}
        return {
            "commands": [f"convert({[str(s) for s in sources]}, ConvertOptions(...))"],
            "config": config,
            "summary": {
                "episodes": result.episodes,
                "frames": result.frames,
                "root": str(result.root),
                "fingerprint": dataset_fingerprint(result.root),
            },
        }

    def train_flags(self, name: str, stage: int) -> list[str]:
        c = self.config
        run = c.runs[name]
        preset = run.stage1 if stage == 1 else run.stage2
        steps = c.stage_steps(run, stage)
        overrides = {**c.policy_overrides.get(preset_type(preset), {}), **run.overrides}
        if stage == 2:
            overrides["stage1_checkpoint"] = str(self.stage1_checkpoint(name))
        return [
            f"--config_path={preset_path(preset)}",
            f"--dataset.repo_id={REPO_ID}",
            f"--dataset.root={self.dataset_root}",
            f"--policy.device={c.device}",
            "--policy.push_to_hub=false",
            f"--steps={steps}",
            f"--batch_size={c.batch_size}",
            f"--save_freq={max(steps // max(c.checkpoints, 1), 1)}",
            f"--log_freq={max(steps // 30, 1)}",
            f"--num_workers={c.num_workers}",
            f"--seed={c.seed}",
            f"--job_name={name}_stage{stage}",
            *(f"--policy.{k}={_flag_value(v)}" for k, v in overrides.items()),
        ]

    def _train(self, name: str, stage: int, folder: Path) -> dict:
        command = lerobot_train(folder / "train", self.train_flags(name, stage))
        resolved = last_checkpoint(folder / "train") / "train_config.json"
        return {
            "commands": [command],
            "config": json.loads(resolved.read_text()),
            "summary": {
                "checkpoint": str(resolved.parent),
                "steps": self.config.stage_steps(self.config.runs[name], stage),
            },
        }

    def updates(self, name: str) -> list[int]:
        """Updates of each stage this run trains itself (Stage 1, Stage 2 / the only stage)."""
        run = self.config.runs[name]
        if run.stage1_from:
            return [0, self.config.stage_steps(run, 2)]
        return [self.config.stage_steps(run, s) for s in ((1,) if run.single_stage else (1, 2))]

    def eval_command(self, name: str, folder: Path) -> list[str]:
        c = self.config
        command = [
            str(Path(sys.executable).parent / "lerobot-index"),
            "eval",
            f"--policy-path={self.policy_checkpoint(name)}",
            f"--output-dir={folder}",
            f"--tasks={','.join(c.task_names)}",
            f"--hand={c.hand}",
            f"--n-episodes={c.eval_episodes}",
            f"--seed={c.eval_seed}",
            f"--max-videos={c.max_videos}",
            f"--workers={c.eval_workers}",
            f"--device={c.device}",
        ]
        if c.eval_episode_length is not None:
            command.append(f"--episode-length={c.eval_episode_length}")
        return command

    def _eval(self, name: str, folder: Path) -> dict:
        for stale in ("episodes.json", "funnel.json", "videos"):  # of an interrupted attempt
            path = folder / stale
            shutil.rmtree(path) if path.is_dir() else path.unlink(missing_ok=True)
        command = self.eval_command(name, folder)
        run_tool(command)
        summary = json.loads((folder / "funnel.json").read_text())
        return {"commands": [command], "config": summary["settings"], "summary": summary["pooled"]}

    def sweep_command(self, folder: Path) -> list[str]:
        c = self.config
        command = [
            str(Path(sys.executable).parent / "lerobot-index"),
            "sweep-gamma",
            f"--policy-path={self.policy_checkpoint(c.sweep_run)}",
            f"--output-dir={folder}",
            f"--tasks={','.join(c.sweep_tasks or c.task_names)}",
            f"--hand={c.hand}",
            f"--n-episodes={c.sweep_episodes or c.eval_episodes}",
            f"--offsets={','.join(str(k) for k in c.sweep_offsets)}",
            f"--seed={c.eval_seed}",
            f"--workers={c.eval_workers}",
            f"--device={c.device}",
        ]
        if c.eval_episode_length is not None:
            command.append(f"--episode-length={c.eval_episode_length}")
        return command

    def _sweep(self, folder: Path) -> dict:
        command = self.sweep_command(folder)  # resumable itself: finished offsets are kept
        run_tool(command)
        sweep = json.loads((folder / "sweep.json").read_text())
        return {"commands": [command], "config": {"run": self.config.sweep_run}, "summary": sweep["tasks"]}

    # --- results -------------------------------------------------------------------------------------
    def report(self) -> dict:
        """The table of every run evaluated so far (all of them once the comparison has finished)."""
        from lerobot_index.analysis.funnel_report import funnel_table, load_episodes, markdown, plot

        c = self.config
        done = [s for s in self.steps() if self.is_done(s)]
        timings = {s.folder: _read_record(self.out / s.folder)["wall_s"] for s in done}
        evaluated = [name for name in c.runs if f"runs/{name}/eval" in timings]
        if not evaluated:
            raise RuntimeError(f"no run of {self.out} has been evaluated yet: nothing to report")
        episodes = {name: load_episodes(self.run_dir(name) / "eval") for name in evaluated}
        seeds = {name: [(e["task"], e["seed"]) for e in eps] for name, eps in episodes.items()}
        reference = next(iter(seeds.values()))
        differing = [name for name, s in seeds.items() if s != reference]
        if differing:
            raise RuntimeError(f"runs {differing} were evaluated on other episodes than the others")
        table = funnel_table({c.runs[name].label: eps for name, eps in episodes.items()})
        plot(table, self.out / "funnel.png")
        sweep = None
        if c.sweep_run is not None and (self.out / "sweep_gamma" / "sweep.json").is_file():
            sweep = json.loads((self.out / "sweep_gamma" / "sweep.json").read_text())
        results = {
            "table": table,
            "runs": {name: {**asdict(run), "updates": self.updates(name)} for name, run in c.runs.items()},
            "not_evaluated": [name for name in c.runs if name not in evaluated],
            "eval_seeds": {t: sorted({s for task, s in reference if task == t}) for t in c.task_names},
            "sweep_gamma": sweep,
            "wall_s": timings,
            "config": asdict(c),
            "config_file": str(self.config_file) if self.config_file else None,
            "command": " ".join(sys.argv),
            "git": self.commit,
            "machine": machine(),
            "finished": _now(),
        }
        (self.out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
        (self.out / "results.md").write_text(_results_markdown(results, markdown(table)))
        return results


def _results_markdown(results: dict, table_md: str) -> str:
    c = results["config"]
    git = results["git"]
    lines = [
        "# lerobot-index compare",
        "",
        f"- command: `{results['command']}`",
        f"- commit: `{git['commit']}`" + (" (uncommitted changes)" if git["dirty"] else ""),
        f"- machine: {json.dumps(results['machine'])}",
        "- data: " + ", ".join(f"{t['task']} {t['demos']} demos" for t in c["tasks"]) + f" ({c['hand']}, "
        f"{c['image_size']}² cameras); batch {c['batch_size']}, seed {c['seed']}, device {c['device']}",
        f"- eval: {c['eval_episodes']} episodes per task, seeds {c['eval_seed']}–"
        f"{c['eval_seed'] + c['eval_episodes'] - 1}, the same for every run",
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
        "## Runs",
        "",
        "| run | stages (preset: updates) | wall (min) |",
        "|---|---|---|",
    ]
    for name, run in results["runs"].items():
        walls = {k: v for k, v in results["wall_s"].items() if k.startswith(f"runs/{name}/")}
        presets = [run["stage1"] or "", run["stage2"] or ""][: len(run["updates"])]
        stages = [f"{p}: {n}" for p, n in zip(presets, run["updates"], strict=True) if p]
        if run["stage1_from"]:
            stages.insert(0, f"Stage 1 of {run['stage1_from']}")
        wall = " + ".join(f"{k.rsplit('/', 1)[1]} {v / 60:.1f}" for k, v in walls.items())
        lines.append(f"| {run['label']} (`{name}`) | {', '.join(stages)} | {wall} |")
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
        for task, by_offset in sweep["tasks"].items():
            rates = [by_offset[str(k)]["SR_task"] for k in offsets]
            lines.append(
                f"| {task} | " + " | ".join("–" if r is None else f"{100 * r:.0f}" for r in rates) + " |"
            )
        lines += ["", "![sweep](sweep_gamma/sweep.png)"]
    return "\n".join(lines) + "\n"


def _hms(seconds: float) -> str:
    seconds = int(seconds)
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def _read_record(folder: Path) -> dict:
    return json.loads((folder / "run.json").read_text())


def dataset_fingerprint(root: Path) -> str:
    """sha256 of every frame's episode index and action: equal for a dataset rebuilt from the same demos."""
    import hashlib

    import numpy as np
    import pyarrow.parquet as pq

    digest = hashlib.sha256()
    for file in sorted((Path(root) / "data").rglob("*.parquet")):
        table = pq.read_table(file, columns=["episode_index", "frame_index", "action"])
        for column in ("episode_index", "frame_index", "action"):
            values = table.column(column).to_pylist()
            digest.update(np.asarray(values, dtype=np.float64).tobytes())
    return digest.hexdigest()[:16]


class ResultsStore:
    """A comparison's records without its data and checkpoints (each step's run.json and marker, every
    eval's episodes, the sweep, the table): small enough to commit, so that a comparison longer than one
    sitting goes on from another machine. Steps recorded here are skipped, and redone only when a step that
    still has to run needs their outputs (the dataset, a Stage-1 checkpoint); a rebuilt dataset must equal
    the recorded one (`dataset_fingerprint`)."""

    SKIPPED_DIRS = frozenset({"train", "dataset", "videos"})
    MAX_BYTES = 5_000_000  # a larger record is stored gzip-compressed (an eval's episodes: 5 MB -> 0.8 MB)
    PACKED = ".store.gz"  # only the store's own compressed copies: a step's own .gz outputs stay as they are

    def __init__(self, root: Path):
        self.root = Path(root)

    def check_config(self, config_text: str) -> None:
        recorded = self.root / "config.json"
        if recorded.is_file() and recorded.read_text() != config_text:
            raise ValueError(
                f"{recorded} records another configuration than this one: its results cannot be mixed with "
                "this run's (use another --results-dir, or delete that one to start over)"
            )

    def import_records(self, out: Path, folders: list[str]) -> list[str]:
        imported = []
        for folder in folders:
            source = self.root / folder
            if (source / ".done").is_file() and not (out / folder / ".done").is_file():
                shutil.copytree(source, out / folder, dirs_exist_ok=True)
                for packed in (out / folder).rglob(f"*{self.PACKED}"):
                    packed.with_name(packed.name.removesuffix(self.PACKED)).write_bytes(
                        gzip.decompress(packed.read_bytes())
                    )
                    packed.unlink()
                imported.append(folder)
        return imported

    def export(self, out: Path, folder: str) -> None:
        source = out / folder
        for path in sorted(source.rglob("*")):
            relative = path.relative_to(source)
            if not path.is_file() or self.SKIPPED_DIRS & set(relative.parts[:-1]):
                continue
            if path.suffix == ".hdf5":
                continue
            target = self.root / folder / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            if path.stat().st_size > self.MAX_BYTES:
                packed = gzip.compress(path.read_bytes(), mtime=0)  # mtime=0: the same record, the same bytes
                if len(packed) <= self.MAX_BYTES:
                    target.with_name(target.name + self.PACKED).write_bytes(packed)
                else:
                    logger.warning("%s: %d bytes compressed, not stored (too large)", path, len(packed))
                continue
            shutil.copy2(path, target)
        shutil.copy2(out / "config.json", self.root / "config.json")

    def export_results(self, out: Path) -> None:
        for name in ("results.json", "results.md", "funnel.png", "config.json"):
            if (out / name).is_file():
                shutil.copy2(out / name, self.root / name)


def run_compare(
    config: str | Path, output_dir: Path, results_dir: Path | None = None, only: list[str] | None = None
) -> dict:
    path = resolve_config_path(config)
    return Comparison(CompareConfig.load(path), output_dir, config_file=path, results_dir=results_dir).run(
        only
    )
