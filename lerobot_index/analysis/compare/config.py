"""A comparison's configuration: the tasks' data, the runs (presets and updates), evaluation and the sweep."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from lerobot_index.analysis.compare.claims import Claim
from lerobot_index.envs.tasks import EVAL_SEED, VALIDATION_SEED, check_environment_state
from lerobot_index.intent.bounds import DEFAULT_HIGH_PERCENTILE, DEFAULT_LOW_PERCENTILE, check_percentiles
from lerobot_index.policies_configs import preset_path

REPO_ID = "local/index_compare"
"""Repo id of the comparison's one dataset (all tasks)."""

REPORT_ONLY_FIELDS = ("claims",)
"""Fields that say how the report reads the results, not how they are made: left out of the configuration a
results store records and checks, so that adding a claim keeps every finished step."""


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
    seed: int | None = None
    """Training seed of this run; None = the configuration's `seed`. The training seeds of one method are
    runs with the same label and other seeds: the table pools their episodes under that label."""
    eval_of: str | None = None
    """Instead of training: evaluate the checkpoint of this earlier run (with its seed) under
    `eval_overrides`, e.g. InDex's decoder sampled with DDPM-100 instead of the DDIM-10 it trained with."""
    eval_overrides: dict = field(default_factory=dict)
    """Policy fields set on the loaded checkpoint for this run's evaluation only (`lerobot-index eval
    --policy-overrides`); the weights are the trained ones."""

    @property
    def single_stage(self) -> bool:
        return self.stage2 is None

    @property
    def trains(self) -> bool:
        return self.eval_of is None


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
    use_cameras: bool = True
    """Render the cameras into the dataset and the eval env (the pixel track); False = the state track:
    nothing is rendered anywhere, and the policies read proprioception, the hand history and
    `environment_state` (required then)."""
    environment_state: str | None = None
    """Convert with `observation.environment_state` in this layout, which every run then reads (ACT and
    Diffusion Policy natively, InDex's tiny backbone as a context token) and the eval env gives: "task" =
    the 16 task-agnostic values (object pose, reach, goal; the same on every task, so one dataset holds
    several tasks), "object" = robosuite's `object-state` (single-task configurations only: its size differs
    per task). None: cameras and proprioception only, as the paper."""
    gamma_low_percentile: float = DEFAULT_LOW_PERCENTILE
    """Percentile of each task's commanded apertures taken as d_min (γ = 1); see `lerobot-index convert
    --gamma-low-percentile` (a hold looser than the closing's command needs a higher one)."""
    gamma_high_percentile: float = DEFAULT_HIGH_PERCENTILE
    """Percentile of each task's commanded apertures taken as d_max (γ = 0)."""
    device: str = "cpu"
    """Training and eval device: the GPU scale knob (`cuda`), with the steps, batch and workers."""
    seed: int = 0
    """Training seed of every run that names none."""
    steps_stage1: int = 1500
    steps_stage2: int = 1000
    steps_single: int | None = None
    """Updates of one-stage runs; None = steps_stage1 + steps_stage2 (as many as a two-stage run)."""
    index_cosine_per_stage: bool = False
    """InDex runs decay their learning rates along a cosine to the end of each stage they train
    (`scheduler_decay_steps` = that stage's updates; IndexConfig's default is a constant rate). Diffusion
    Policy's preset has its own cosine over the run; ACT trains at a constant rate, as in LeRobot."""
    batch_size: int = 32
    num_workers: int = 0
    """lerobot-train data-loader workers (0: read in the training process, fastest on a 2-core CPU)."""
    ema: dict | None = None
    """LeRobot's EMA of the trained weights in every training stage (`--ema.<key>=<value>`, e.g.
    `{"type": "warmup"}`): the averaged weights (`pretrained_model_ema/`) are what Stage 2 starts from, what
    validation chooses among and what is evaluated. None = the trained weights themselves."""
    checkpoints: int = 2
    """Checkpoints saved per training stage (the last one is what resumes; with `validation_episodes`, every
    checkpoint of a run's last stage is a candidate for what is evaluated)."""
    validation_episodes: int = 0
    """Per task and checkpoint: rollouts on seeds `validation_seed`, +1, ... that choose which checkpoint of
    a run's last stage is evaluated (the most task successes; a tie goes to the later one). 0 = evaluate
    the last checkpoint."""
    validation_seed: int = VALIDATION_SEED
    eval_episodes: int = 50
    """Per task; episode i of every task uses seed eval_seed + i, for every run."""
    eval_seed: int = EVAL_SEED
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
    claims: list[Claim] = field(default_factory=list)
    """The paper's orderings of two methods (by label), each checked on the bootstrap difference in the
    report's "The paper's claims" table."""
    description: str = ""

    @classmethod
    def from_dict(cls, data: dict) -> CompareConfig:
        data = dict(data)
        data["tasks"] = [TaskData(**t) for t in data["tasks"]]
        data["runs"] = {name: RunSpec(**spec) for name, spec in data["runs"].items()}
        data["claims"] = [Claim(**claim) for claim in data.get("claims", [])]
        config = cls(**data)
        config.validate()
        return config

    @classmethod
    def load(cls, path: str | Path) -> CompareConfig:
        return cls.from_dict(json.loads(resolve_config_path(path).read_text()))

    def validate(self) -> None:
        seen_stage1, trained = set(), set()
        for name, run in self.runs.items():
            if not run.trains:
                self._validate_eval_only(name, run, trained)
                continue
            trained.add(name)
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
        if self.ema is not None:
            check_ema(self.ema)
        if self.validation_episodes < 0:
            raise ValueError(
                f"validation_episodes={self.validation_episodes}: give 0 (no validation) or more"
            )
        validation = range(self.validation_seed, self.validation_seed + self.validation_episodes)
        if set(validation) & set(range(self.eval_seed, self.eval_seed + self.eval_episodes)):
            raise ValueError(
                f"validation seeds {validation.start}-{validation.stop - 1} overlap the eval seeds "
                f"{self.eval_seed}-{self.eval_seed + self.eval_episodes - 1}: a checkpoint chosen on the "
                "seeds it is reported on is not a held-out result (move validation_seed)"
            )
        if self.sweep_run is not None and self.sweep_run not in trained:
            raise ValueError(f"sweep_run={self.sweep_run!r} is not one of the runs that train")
        unknown = sorted(set(self.sweep_tasks or []) - {t.task for t in self.tasks})
        if unknown:
            raise ValueError(f"sweep_tasks {unknown} are not among the configuration's tasks")
        if len({t.task for t in self.tasks}) != len(self.tasks):
            raise ValueError("each task may appear once in `tasks`")
        check_percentiles(
            self.gamma_low_percentile,
            self.gamma_high_percentile,
            "gamma_low_percentile / gamma_high_percentile",
        )
        if self.environment_state is not None:
            check_environment_state(self.environment_state)
        if not self.use_cameras and self.environment_state is None:
            raise ValueError(
                "use_cameras=false needs environment_state: without cameras the policies must read the "
                'object pose ("task", or "object" for one task)'
            )
        runs_by_label: dict[str, set[int]] = {}
        for name, run in self.runs.items():
            seeds = runs_by_label.setdefault(run.label, set())
            seed = self.run_seed(name)
            if seed in seeds:
                raise ValueError(
                    f"run {name!r}: another run labelled {run.label!r} has training seed {seed}; runs of one "
                    "label are its training seeds and pool under it"
                )
            seeds.add(seed)
        for claim in self.claims:
            claim.check(set(runs_by_label), self.task_names)
        if self.environment_state == "object" and len(self.tasks) > 1:
            raise ValueError(
                'environment_state="object" differs in size per task, and one dataset holds one size: use '
                '"task" (the same 16 values on every task) for a configuration of several tasks'
            )

    def _validate_eval_only(self, name: str, run: RunSpec, trained: set[str]) -> None:
        if run.eval_of not in trained:
            raise ValueError(f"run {name!r}: eval_of={run.eval_of!r} must name an earlier run that trains")
        stages = (run.stage1, run.stage2, run.stage1_from, run.steps_stage1, run.steps_stage2)
        if any(stages) or run.overrides:
            raise ValueError(
                f"run {name!r}: an eval_of run trains nothing; give its evaluation settings in eval_overrides"
            )
        if run.seed is not None and run.seed != self.run_seed(run.eval_of):
            raise ValueError(
                f"run {name!r}: its seed is that of {run.eval_of!r}, whose checkpoint it evaluates (leave it "
                "out)"
            )

    def recorded(self) -> dict:
        """The configuration as a results store records it: every field but `REPORT_ONLY_FIELDS`."""
        return {k: v for k, v in asdict(self).items() if k not in REPORT_ONLY_FIELDS}

    def trained_run(self, name: str) -> str:
        """The run whose checkpoint `name` evaluates: itself, or its `eval_of`."""
        return self.runs[name].eval_of or name

    def run_seed(self, name: str) -> int:
        seed = self.runs[self.trained_run(name)].seed
        return self.seed if seed is None else seed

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


def check_ema(ema: dict) -> None:
    """Refuse an EMA that lerobot-train would refuse, before anything trains."""
    from lerobot.optim import EMAConfig

    settings = dict(ema)
    name = settings.pop("type", None)
    choices = sorted(EMAConfig.get_known_choices())
    if name not in choices:
        raise ValueError(f"ema={ema}: give its type, one of {choices} (LeRobot's EMAConfig)")
    try:
        EMAConfig.get_choice_class(name)(**settings)
    except (TypeError, ValueError) as error:
        raise ValueError(f"ema={ema}: {error}") from None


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
