"""A comparison as resumable steps: collect each task, convert, train every run's stages, evaluate, sweep."""

from __future__ import annotations

import json
import logging
import shutil
import sys
import time
from dataclasses import asdict
from functools import partial
from pathlib import Path

from lerobot.utils.constants import PRETRAINED_MODEL_DIR, PRETRAINED_MODEL_EMA_DIR

from lerobot_index.analysis.compare.config import (
    REPO_ID,
    CompareConfig,
    TaskData,
    preset_type,
    resolve_config_path,
)
from lerobot_index.analysis.compare.report import write_report
from lerobot_index.analysis.compare.store import ResultsStore, dataset_fingerprint
from lerobot_index.analysis.eval_progress import checkpoint_digest
from lerobot_index.cli_options import flag_value, format_key_values
from lerobot_index.policies_configs import preset_path
from lerobot_index.steps import Step, git_commit, hms, is_done, read_record, run_step
from lerobot_index.training import last_checkpoint, lerobot_train, run_tool

logger = logging.getLogger(__name__)


class Comparison:
    """One comparison in its output folder: its steps (`steps`), which of them to run (`plan`), running them
    (`run`), and the results store it reads finished steps from and writes them to."""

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
        """What is evaluated (of the `eval_of` run for one): the checkpoint of the last training stage that
        won the validation rollouts, or that stage's last checkpoint without validation."""
        train_dir = self.out / self.last_stage(name) / "train"
        if not self.config.validation_episodes:
            return self.weights(last_checkpoint(train_dir).parent)
        chosen = read_record(self.out / self.select_step(name))["summary"]["chosen"]
        return self.weights(train_dir / "checkpoints" / chosen)

    def weights(self, checkpoint: Path) -> Path:
        """The policy folder of a lerobot-train checkpoint that this comparison uses: the EMA weights with
        `ema`, the trained ones without."""
        return checkpoint / (PRETRAINED_MODEL_EMA_DIR if self.config.ema else PRETRAINED_MODEL_DIR)

    def select_step(self, name: str) -> str:
        """The step folder of the validation rollouts that choose the checkpoint `name` evaluates."""
        return f"runs/{self.config.trained_run(name)}/select"

    def stage1_checkpoint(self, name: str) -> Path:
        run = self.config.runs[name]
        return self.weights(
            last_checkpoint(self.run_dir(run.stage1_from or name) / "train_stage1" / "train").parent
        )

    # --- the plan ------------------------------------------------------------------------------------
    def steps(self) -> list[Step]:
        c = self.config
        collects = tuple(f"data/collect_{t.task}" for t in c.tasks)
        steps = [
            Step(folder, lambda d, t=t: self._collect(t), present=partial(self.demos_collected, t))
            for folder, t in zip(collects, c.tasks, strict=True)
        ]
        steps.append(
            Step(
                "data/convert",
                lambda d: self._convert(),
                needs=collects,
                present=self.dataset_converted,
            )
        )
        for name, run in c.runs.items():
            if run.trains and run.stage1 is not None:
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
            needs = (self.last_stage(name),)
            if c.validation_episodes:
                if run.trains:
                    select = Step(self.select_step(name), lambda d, n=name: self._select(n, d), needs=needs)
                    steps.append(select)
                needs += (self.select_step(name),)
            steps.append(Step(f"runs/{name}/eval", lambda d, n=name: self._eval(n, d), needs=needs))
        if c.sweep_run is not None:
            needs = (self.last_stage(c.sweep_run),)
            if c.validation_episodes:
                needs += (self.select_step(c.sweep_run),)
            steps.append(Step("sweep_gamma", self._sweep, needs=needs))
        return steps

    def demos_collected(self, task: TaskData) -> bool:
        """Whether this machine holds all of a task's demos (a collect killed midway leaves fewer)."""
        from lerobot_index.experts.demo_hdf5 import count_demos

        path = self.demo_file(task)
        return path.is_file() and count_demos(path) >= task.demos

    def dataset_converted(self) -> bool:
        """Whether this machine holds the converted dataset with every task's demos."""
        info = self.dataset_root / "meta" / "info.json"
        expected = sum(t.demos for t in self.config.tasks)
        return info.is_file() and json.loads(info.read_text()).get("total_episodes") == expected

    def stage_trained(self, name: str, stage: int) -> bool:
        """Whether this machine holds the finished checkpoint of a run's stage (a half-trained copy of a stage
        recorded finished in a results store is not)."""
        from lerobot.common.train_utils import get_step_identifier

        model = last_checkpoint(self.run_dir(name) / f"train_stage{stage}" / "train")
        steps = self.config.stage_steps(self.config.runs[name], stage)
        return model.is_dir() and model.parent.resolve().name == get_step_identifier(steps, steps)

    def last_stage(self, name: str) -> str:
        """The step folder of the last stage trained for what `name` evaluates."""
        name = self.config.trained_run(name)
        stage = "train_stage1" if self.config.runs[name].single_stage else "train_stage2"
        return f"runs/{name}/{stage}"

    def is_done(self, step: Step) -> bool:
        return is_done(self.out, step)

    def plan(self, only: list[str] | None = None) -> tuple[list[Step], list[Step]]:
        """(the selected steps, the ones of them to run) in execution order. `only`: these runs (and the
        sweep if its run is among them) instead of every run. A step runs when it is not done, when a step
        that runs needs outputs of it that are not on disk (a step recorded in a results store), or when it
        was recorded from a training stage that runs again."""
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
        # A recorded stage trained again may not give the same weights: whatever was recorded from the old
        # ones (its choice of checkpoint, evaluations, later stages) is redone with it (`run` keeps those
        # records when the weights come out identical).
        from_new_weights = {f for f in pending if is_training(f) and self.is_done(by_folder[f])}
        for step in steps:  # in order: a step's needs come before it
            if set(step.needs) & from_new_weights and (step.folder in pending or self.is_done(step)):
                pending.add(step.folder)
                from_new_weights.add(step.folder)
        selected = {s.folder for s in targets} | pending
        return [s for s in steps if s.folder in selected], [s for s in steps if s.folder in pending]

    def upstream_training(self, folder: str) -> set[str]:
        """The training steps whose outputs the step `folder` reads, directly or through other steps."""
        by_folder = {s.folder: s for s in self.steps()}
        found, queue = set(), list(by_folder[folder].needs)
        while queue:
            need = queue.pop()
            if need not in found:
                found.add(need)
                queue.extend(by_folder[need].needs)
        return {f for f in found if is_training(f)}

    @property
    def config_text(self) -> str:
        """The configuration as recorded in OUT/config.json (and in a results store)."""
        return json.dumps(self.config.recorded(), indent=2) + "\n"

    def import_store(self) -> None:
        """Take the records of the steps the results store has finished and this output folder has not, and
        give the store those this folder finished that it has no record of."""
        if self.store is None:
            return
        self.store.check_config(self.config_text)
        folders = [s.folder for s in self.steps()]
        imported = self.store.import_records(self.out, folders)
        if imported:
            logger.info("from the results store %s: %d finished steps", self.store.root, len(imported))
        exported = self.store.export_unrecorded(self.out, folders)
        if exported:
            logger.info("to the results store %s: %d steps finished before", self.store.root, len(exported))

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
        retrained, reproduced = set(), set()  # training steps redone here / those giving the recorded weights
        start = time.perf_counter()
        for index, step in enumerate(steps, 1):
            folder = self.out / step.folder
            elapsed = hms(time.perf_counter() - start)
            recorded = read_record(folder) if self.is_done(step) else None
            upstream = self.upstream_training(step.folder) & retrained
            if recorded is not None and upstream and upstream <= reproduced and step.present():
                logger.info(
                    "[%d/%d] %-36s kept: %s trained again to the recorded weights",
                    *(index, len(steps), step.folder, ", ".join(sorted(upstream))),
                )
                continue
            if step.folder not in run_now:
                logger.info(
                    "[%d/%d] %-36s done before, skipped (elapsed %s)", index, len(steps), step.folder, elapsed
                )
                continue
            logger.info("[%d/%d] %-36s running ... (elapsed %s)", index, len(steps), step.folder, elapsed)
            if recorded is not None and upstream:
                shutil.rmtree(folder)  # records of the old weights; nothing of them may be reused
            record = run_step(self.out, step, self.commit)
            self._check_reproduced(step, recorded, record)
            if is_training(step.folder) and recorded is not None:
                retrained.add(step.folder)
                if same_weights(recorded, record):
                    reproduced.add(step.folder)
            if self.store is not None:
                self.store.export(self.out, step.folder)
            logger.info("[%d/%d] %-36s finished in %s", index, len(steps), step.folder, hms(record["wall_s"]))
        results = write_report(self)
        if self.store is not None:
            self.store.export_results(self.out)
        logger.info(
            "compare: %d steps in %s; results in %s",
            len(steps),
            hms(time.perf_counter() - start),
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

    def convert_options(self):
        """The conversion of every task's demos into the comparison's one dataset."""
        from lerobot_index.converters.convert import ConvertOptions

        c = self.config
        return ConvertOptions(
            repo_id=REPO_ID,
            root=self.dataset_root,
            image_size=c.image_size,
            use_videos=c.use_videos,
            aperture=c.aperture,
            gamma_low_percentile=c.gamma_low_percentile,
            gamma_high_percentile=c.gamma_high_percentile,
            environment_state=c.environment_state,
            **({} if c.use_cameras else {"cameras": {}, "camera_fovy": {}}),
            workers=c.convert_workers,
            resume=True,
        )

    def _convert(self) -> dict:
        from lerobot_index.converters.convert import EXIT_OK, convert

        sources = [self.demo_file(t) for t in self.config.tasks]
        options = self.convert_options()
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
        policy_type = preset_type(preset)
        schedule = (
            {"scheduler_decay_steps": steps} if c.index_cosine_per_stage and policy_type == "index" else {}
        )
        overrides = {**schedule, **c.policy_overrides.get(policy_type, {}), **run.overrides}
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
            f"--seed={c.run_seed(name)}",
            f"--job_name={name}_stage{stage}",
            *(f"--policy.{k}={flag_value(v)}" for k, v in overrides.items()),
            *(f"--ema.{k}={flag_value(v)}" for k, v in (c.ema or {}).items()),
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
                # the weights only: the configs beside them hold this machine's paths
                "weights_sha256": checkpoint_digest(self.weights(resolved.parent.parent), "*.safetensors"),
            },
        }

    def updates(self, name: str) -> list[int]:
        """Updates of each stage this run trains itself (Stage 1, Stage 2 / the only stage); an `eval_of`
        run: those of the run it evaluates."""
        run = self.config.runs[self.config.trained_run(name)]
        if run.stage1_from:
            return [0, self.config.stage_steps(run, 2)]
        return [self.config.stage_steps(run, s) for s in ((1,) if run.single_stage else (1, 2))]

    def _rollout_command(
        self,
        tool: str,
        checkpoint: Path,
        folder: Path,
        tasks: list[str],
        episodes: int,
        seed: int | None = None,
    ) -> list[str]:
        """`lerobot-index eval` / `sweep-gamma` of a checkpoint, with the settings both share (on the eval
        seeds unless `seed` is given)."""
        c = self.config
        command = [
            str(Path(sys.executable).parent / "lerobot-index"),
            tool,
            f"--policy-path={checkpoint}",
            f"--output-dir={folder}",
            f"--tasks={','.join(tasks)}",
            f"--hand={c.hand}",
            f"--n-episodes={episodes}",
            f"--seed={c.eval_seed if seed is None else seed}",
            f"--workers={c.eval_workers}",
            f"--device={c.device}",
        ]
        if c.eval_episode_length is not None:
            command.append(f"--episode-length={c.eval_episode_length}")
        return command

    def eval_command(self, name: str, folder: Path) -> list[str]:
        c = self.config
        command = self._rollout_command(
            "eval", self.policy_checkpoint(name), folder, c.task_names, c.eval_episodes
        )
        overrides = c.runs[name].eval_overrides
        if overrides:
            command.append(f"--policy-overrides={format_key_values(overrides)}")
        return [*command, f"--max-videos={c.max_videos}"]

    def candidate_checkpoints(self, name: str) -> dict[str, Path]:
        """Step id -> checkpoint, for every checkpoint the last stage of run `name` saved."""
        saved = self.out / self.last_stage(name) / "train" / "checkpoints"
        return {
            d.name: self.weights(d)
            for d in sorted(saved.iterdir())
            if d.name != "last" and self.weights(d).is_dir()
        }

    def _select(self, name: str, folder: Path) -> dict:
        """Every saved checkpoint of the run's last stage on the validation seeds; the most task successes
        wins, the later checkpoint on a tie. Finished checkpoints and episodes are kept across an
        interruption."""
        c = self.config
        candidates = self.candidate_checkpoints(name)
        commands, successes = [], {}
        for step_id, checkpoint in candidates.items():
            sub = folder / step_id
            command = self._rollout_command(
                "eval", checkpoint, sub, c.task_names, c.validation_episodes, c.validation_seed
            )
            command.append("--max-videos=0")
            if not (sub / "funnel.json").is_file():
                run_tool(command)  # an interrupted attempt's finished episodes are kept (eval_progress)
            commands.append(command)
            successes[step_id] = json.loads((sub / "funnel.json").read_text())["pooled"]["counts"]["task"]
        chosen = max(reversed(list(successes)), key=successes.__getitem__)
        return {
            "commands": commands,
            "config": {
                "tasks": c.task_names,
                "episodes_per_task": c.validation_episodes,
                "seed": c.validation_seed,
            },
            "summary": {"task_successes": successes, "chosen": chosen, "checkpoint": str(candidates[chosen])},
        }

    def _eval(self, name: str, folder: Path) -> dict:
        # An interrupted attempt's finished episodes are kept by the eval itself (eval_progress); its
        # records of the whole run, if it got that far, are of a step that did not finish.
        for stale in ("episodes.json", "funnel.json"):
            (folder / stale).unlink(missing_ok=True)
        command = self.eval_command(name, folder)
        run_tool(command)
        summary = json.loads((folder / "funnel.json").read_text())
        return {"commands": [command], "config": summary["settings"], "summary": summary["pooled"]}

    def sweep_command(self, folder: Path) -> list[str]:
        c = self.config
        tasks, episodes = c.sweep_tasks or c.task_names, c.sweep_episodes or c.eval_episodes
        command = self._rollout_command(
            "sweep-gamma", self.policy_checkpoint(c.sweep_run), folder, tasks, episodes
        )
        return [*command, f"--offsets={','.join(str(k) for k in c.sweep_offsets)}"]

    def _sweep(self, folder: Path) -> dict:
        command = self.sweep_command(folder)  # resumable itself: finished offsets are kept
        run_tool(command)
        sweep = json.loads((folder / "sweep.json").read_text())
        return {"commands": [command], "config": {"run": self.config.sweep_run}, "summary": sweep["tasks"]}


def is_training(folder: str) -> bool:
    return Path(folder).name.startswith("train_stage")


def same_weights(recorded: dict, rebuilt: dict) -> bool:
    """Whether a stage trained again gave the weights it was recorded with (unknown for older records)."""
    before = recorded.get("summary", {}).get("weights_sha256")
    return before is not None and before == rebuilt["summary"]["weights_sha256"]


def run_compare(
    config: str | Path, output_dir: Path, results_dir: Path | None = None, only: list[str] | None = None
) -> dict:
    path = resolve_config_path(config)
    return Comparison(CompareConfig.load(path), output_dir, config_file=path, results_dir=results_dir).run(
        only
    )
