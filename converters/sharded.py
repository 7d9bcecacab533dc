"""Conversion shards on datatrove, as LeRobot ports its largest datasets (`examples/port_datasets/`).

The plan (every input opened and checked, the episode list fixed, the problems found so far) is made once,
before any shard starts, and kept in the staging folder. Task `rank` of `world_size` then writes every
`world_size`-th planned episode (`rank`, `rank + world_size`, ...: long and short files spread evenly) as
a finished part; the finish step merges all parts in source order, calibrates γ on all of them and writes
the report, once. Calibration and the problems report are therefore global by construction: nothing is
computed per shard but the parts and the episodes that failed (one `.failed.json` each, read by the
finish step).

Resume: datatrove skips the tasks with a completion record; a rerun task skips its episodes whose part is
finished, so a killed task loses at most the episode in flight. `local` runs the shards in this machine's
processes and then the finish step in this process; `slurm` submits a job array for the shards and a
finish job that starts after all of them (`afterok`), and returns.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from datatrove.pipeline.base import PipelineStep
from lerobot_index.converters import episode_job
from lerobot_index.converters.writer import part_done

from lerobot_index.errors import UserError

DATATROVE_DIR = "datatrove"
SLURM_JOBS_FILE = "slurm_jobs.json"


def part_dir(staging: Path, index: int) -> Path:
    return staging / "parts" / f"episode_{index:06d}"


def failed_file(staging: Path, index: int) -> Path:
    return staging / "parts" / f"episode_{index:06d}.failed.json"


def pending_jobs(jobs: list[dict], staging: Path) -> list[dict]:
    """The jobs whose episode has neither a finished part nor a recorded failure."""
    return [
        j
        for j in jobs
        if part_done(Path(j["part_dir"])) is None and not failed_file(staging, j["episode"]["index"]).exists()
    ]


def convert_jobs(jobs: list[dict], staging: Path) -> None:
    """Write each job's part; an episode that fails is recorded beside the parts, and the next one goes on."""
    for job in jobs:
        result = episode_job.convert_episode(job)
        if not result["ok"]:
            path = failed_file(staging, job["episode"]["index"])
            path.write_text(json.dumps(result["problem"]))
            episode_job.logger.warning("skipped: %s", result["problem"])


class ConvertShard(PipelineStep):
    """Datatrove step: task `rank` writes its share of the planned episodes as finished parts."""

    name = "🤖 InDex convert shard"
    type = "lerobot_index"

    def __init__(self, staging: str, one_thread: bool):
        super().__init__()
        self.staging = staging
        self.one_thread = one_thread

    def run(self, data=None, rank: int = 0, world_size: int = 1):
        staging = Path(self.staging)
        sources = json.loads((staging / "plan.json").read_text())["sources"]
        jobs = [
            {**job, "source": sources[job["episode"]["file"]]}  # kept once per file in the plan
            for job in json.loads((staging / "jobs.json").read_text())[rank::world_size]
        ]
        if self.one_thread:
            episode_job.init_worker()
        todo = pending_jobs(jobs, staging)
        self.stat_update("episodes", value=len(jobs))
        self.stat_update("already_converted", value=len(jobs) - len(todo))
        try:
            convert_jobs(todo, staging)
        finally:
            episode_job.close_readers()
        yield from ()


class FinishConversion(PipelineStep):
    """Datatrove step (one task, after every shard): merge, annotate γ, report, verify, upload."""

    name = "🤖 InDex merge + γ"
    type = "lerobot_index"

    def __init__(self, inputs: list[str], options, started: float):
        super().__init__()
        self.inputs = inputs
        self.options = options
        self.started = started

    def run(self, data=None, rank: int = 0, world_size: int = 1):
        from lerobot_index.converters.convert import Converter, push

        converter = Converter(self.inputs, self.options)
        plan = json.loads((converter.staging / "plan.json").read_text())
        jobs = json.loads((converter.staging / "jobs.json").read_text())
        complete = not pending_jobs(jobs, converter.staging)
        result = converter.finish(plan, complete=complete, started=self.started)
        episode_job.logger.info(result.summary)
        if self.options.push_to_hub and complete:
            push(result.root, self.options)
        yield from ()


@dataclass
class ShardRun:
    """What a `run_local` call did."""

    complete: bool
    """Every shard finished; False when a task failed."""
    failed_logs: list[Path]
    """The logs of the tasks that did not finish."""


def run_local(logs: Path, staging: Path, tasks: int, workers: int) -> ShardRun:
    """Run the shards on this machine, `workers` processes at once (1: in this process)."""
    from datatrove.executor import LocalPipelineExecutor

    executor = LocalPipelineExecutor(
        [ConvertShard(str(staging), one_thread=workers > 1)],
        tasks=tasks,
        workers=workers,
        logging_dir=str(logs / "convert"),
        start_method="spawn",  # a fresh interpreter per worker: no inherited simulator or GL state
    )
    try:
        executor.run()  # Ctrl-C (KeyboardInterrupt) goes through to the caller
    except Exception:  # a task failed; its log says why, and the others' parts are kept
        episode_job.logger.debug("a conversion task failed", exc_info=True)
    unfinished = executor.get_incomplete_ranks()
    return ShardRun(
        not unfinished, [logs / "convert" / "logs" / f"task_{rank:05d}.log" for rank in unfinished]
    )


def submit_slurm(logs: Path, staging: Path, inputs: list[str], options, started: float) -> dict:
    """Submit the shards as a job array and the finish step as one job that waits for them (`afterok`),
    with `options`' Slurm settings; the job ids (-1: nothing left to run) and where their logs go."""
    from datatrove.executor.slurm import SlurmPipelineExecutor

    _refuse_running_jobs(logs)
    cpus = options.slurm_cpus_per_task
    common = {
        "time": options.slurm_time,
        "partition": options.slurm_partition,
        "mem_per_cpu_gb": options.slurm_mem_per_cpu_gb,
        "env_command": options.slurm_env_command or _activate_this_env(),
        "slurm_logs_folder": str(logs / "slurm"),
        "requeue": False,  # a failed shard is rerun by `--resume`, not by Slurm behind the user's back
    }
    shards = SlurmPipelineExecutor(
        [ConvertShard(str(staging), one_thread=cpus == 1)],
        tasks=options.shards,
        workers=options.workers if options.workers > 1 else -1,
        cpus_per_task=cpus,
        job_name="index_convert",
        logging_dir=str(logs / "convert"),
        **common,
    )
    finish = SlurmPipelineExecutor(
        [FinishConversion(inputs, options, started)],
        tasks=1,
        cpus_per_task=max(2, cpus),
        job_name="index_convert_merge",
        logging_dir=str(logs / "merge"),
        depends=shards,
        skip_completed=False,  # the merge always reruns: a resume may have converted more
        **common,
    )
    finish.run()
    submitted = {"shards": shards.job_id, "merge": finish.job_id, "logs": str(logs)}
    (logs / SLURM_JOBS_FILE).write_text(json.dumps(submitted))
    return submitted


def _activate_this_env() -> str:
    """The job scripts' environment: this Python's virtual environment, or nothing if it is not one."""
    if sys.prefix == sys.base_prefix:
        return ""
    return f"source {Path(sys.prefix) / 'bin' / 'activate'}"


def _refuse_running_jobs(logs: Path) -> None:
    """A resume must not start a second writer of the same parts while the first jobs still run."""
    path = logs / SLURM_JOBS_FILE
    if not path.exists() or shutil.which("squeue") is None:
        return
    jobs = json.loads(path.read_text())
    ids = [str(jobs[k]) for k in ("shards", "merge") if jobs.get(k) not in (None, -1)]
    if not ids:
        return
    out = subprocess.run(
        ["squeue", "-h", "-o", "%i", "-j", ",".join(ids)], capture_output=True, text=True, check=False
    )
    running = sorted({line.split("_")[0] for line in out.stdout.split()})
    if running:
        raise UserError(
            f"the conversion's Slurm jobs {', '.join(running)} are still queued or running",
            fix="wait for them to end (squeue), or cancel them (scancel), then rerun with --resume",
        )
