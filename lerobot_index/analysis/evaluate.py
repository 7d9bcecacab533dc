"""`lerobot-index eval`: any LeRobot policy checkpoint on the robosuite_dex tasks, with the funnel record.

LeRobot's `eval_info.json` keeps only success. This runs LeRobot's own `rollout()` (same processors, same
policy calls as `lerobot-eval`) one seeded episode at a time and keeps everything: per-episode seed, first
reach / grasp-held / success step, per-step contacts, grasp-point distance and EEF position, the policy's
γ̂ chunks where it exposes them (`policy.last_gamma_chunk`), pooled integer counts and the funnel rates.
The first `max_recordings` episodes per task are also written as rerun recordings (`analysis.viz`). An
interrupted eval run again keeps the episodes it finished (`analysis.eval_progress`).
InDex, ACT and Diffusion Policy checkpoints all go through this one path.
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from itertools import chain
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import torch
from lerobot.configs.types import FeatureType
from lerobot.utils.constants import ACTION, OBS_ENV_STATE
from tqdm import tqdm

from lerobot_index.analysis.eval_progress import EpisodeProgress, episode_key
from lerobot_index.analysis.intervals import funnel_with_intervals
from lerobot_index.analysis.viz import HandIntent, record_rollout, rollout_arrays
from lerobot_index.envs.tasks import EVAL_SEED, TASK_STATE_NAMES
from lerobot_index.errors import require

logger = logging.getLogger(__name__)
GAMMA_ATTR = "last_gamma_chunk"


@dataclass
class EvalSettings:
    policy_path: Path
    """A `pretrained_model/` folder written by lerobot-train (or `save_pretrained`)."""
    output_dir: Path
    """episodes.json, funnel.json, videos and recordings go here."""
    tasks: list[str] = field(default_factory=lambda: ["Lift"])
    """Tasks evaluated, comma-separated on the command line: Lift, Stack, PickPlaceCan, NutAssemblyRound."""
    hand: str = "fdh6"
    """Hand model of the env: fdh6 or inspire (an InDex policy must have been trained for it)."""
    n_episodes: int = 50
    """Episodes per task; episode i of every task uses seed `seed + i`."""
    seed: int = EVAL_SEED
    """First episode seed (unseen by the demonstrations, which start at seed 0)."""
    max_videos: int = 10
    """Episodes per task rendered to mp4 (LeRobot's usual eval videos)."""
    max_recordings: int = 0
    """Episodes per task written as rerun recordings, `recordings/<task>/eval_episode_<i>.rrd`: both
    cameras, EEF path, hand joints, γ̂, γ and aperture, funnel events (see `lerobot_index.analysis.viz`)."""
    episode_length: int | None = None
    """Control steps per episode; None = the task's default horizon."""
    device: str | None = None
    """cpu / cuda; None = the checkpoint's device if available, else CPU."""
    env_overrides: dict = field(default_factory=dict)
    """Extra RobosuiteDexEnvConfig fields (e.g. torso_pitch)."""
    policy_overrides: dict = field(default_factory=dict)
    """Policy config fields set after loading the checkpoint (e.g. InDex's `gamma_shift`)."""
    same_initial_state: bool = False
    """Every episode starts from the env seed `seed` (one nominal initial state); only the policy's
    sampling noise differs (torch seed `seed + i`): stochastic rollouts for `lerobot-index trajectories`."""
    workers: int = 1
    """Processes sharing the episodes (each with its own env and policy copy). Every episode is seeded on
    its own (env seed, torch seed), so the records do not depend on how episodes are split."""
    skip_unread_renders: bool = True
    """Render the cameras only at the steps whose frames the policy reads (see `reads_next_frame`): a
    chunking policy re-plans every few steps, and the render is most of a CPU control step. Episodes with
    a video or a recording render every step."""
    torch_threads: int | None = 1
    """Torch CPU threads (None = torch's default). Batch-1 queries of small policies are many tiny ops:
    measured here, one thread answers a tiny InDex DDPM-100 query in 0.22 s where two threads spinning
    against the renderer took 7-40 s."""
    allow_other_hand: bool = False
    """Evaluate an InDex policy with another hand than the one it was trained for (refused otherwise)."""

    def __post_init__(self):
        from lerobot_index.envs.tasks import TASKS
        from lerobot_index.intent import list_hand_models

        self.policy_path = Path(self.policy_path)
        require(
            (self.policy_path / "config.json").is_file(),
            f"no policy checkpoint at {self.policy_path}",
            "--policy-path",
            "give a `pretrained_model/` folder written by lerobot-train (it holds config.json)",
        )
        require(self.n_episodes >= 1, f"{self.n_episodes} episodes: at least 1", "--n-episodes")
        require(
            self.episode_length is None or self.episode_length >= 1,
            f"episode length {self.episode_length} must be positive",
            "--episode-length",
            "or leave it out for the task's horizon",
        )
        require(self.workers >= 1, f"{self.workers} workers: at least 1", "--workers")
        unknown = [t for t in self.tasks if t not in TASKS]
        require(
            bool(self.tasks) and not unknown,
            f"unknown tasks {unknown or self.tasks}",
            "--tasks",
            f"of {sorted(TASKS)}",
        )
        require(
            self.hand in list_hand_models(),
            f"unknown hand {self.hand!r}",
            "--hand",
            f"one of {list_hand_models()}",
        )


def _image_size(policy_cfg) -> int:
    """The policy's camera size; for a state-only policy, the size its videos are rendered at."""
    for key, feature in policy_cfg.input_features.items():
        if key.startswith("observation.images."):
            return int(feature.shape[-1])
    return 128


def reads_next_frame(policy) -> bool:
    """Whether the policy's next `select_action` may read the next observation's camera images.

    Chunking policies run their model only when their action queue is empty, on their last `n_obs_steps`
    observations (InDex and ACT `_action_queue`, Diffusion Policy `_queues["action"]`): with q actions
    still queued the next frame is read only if q < n_obs_steps. A policy without a known queue (ACT with
    temporal ensembling, any other type) is assumed to read every frame.
    """
    queue = getattr(policy, "_action_queue", None)
    if queue is None:
        queue = (getattr(policy, "_queues", None) or {}).get(ACTION)
    if queue is None:
        return True
    return len(queue) < getattr(policy.config, "n_obs_steps", 1)


def _step_callback(records: list, vec, skip_renders: bool):
    """`predicted_latents_callback` for rollout(), called after every `select_action`: stores each newly
    computed γ̂ chunk with its step and, if `skip_renders`, lets the env skip the camera renders the policy
    will not read (the records are identical either way: physics never depends on rendering)."""
    state = {"step": 0, "last": None}

    def callback(policy) -> None:
        chunk = getattr(policy, GAMMA_ATTR, None)
        if chunk is not None and chunk is not state["last"]:
            state["last"] = chunk
            values = chunk.detach().float().cpu().reshape(chunk.shape[0], -1)[0]
            records.append({"step": state["step"], "gamma_hat": [round(float(v), 5) for v in values]})
        state["step"] += 1
        if skip_renders and not reads_next_frame(policy):
            vec.call("skip_next_render")

    return callback


def evaluate_policy(settings: EvalSettings) -> dict:
    """Run the evaluation; writes `episodes.json`, `funnel.json` and videos under `settings.output_dir`."""
    import lerobot.policies.factory  # noqa: F401  registers LeRobot's policy types (ACT, Diffusion, ...)
    from lerobot.configs.policies import PreTrainedConfig

    import lerobot_index  # noqa: F401  registers index types for checkpoints of this plugin

    policy_cfg = PreTrainedConfig.from_pretrained(Path(settings.policy_path).resolve())
    trained_hand = getattr(policy_cfg, "hand", None) if policy_cfg.type == "index" else None
    require(
        trained_hand in (None, settings.hand) or settings.allow_other_hand,
        f"the policy was trained for the {trained_hand} hand, the env would have the {settings.hand} hand",
        f"{settings.policy_path}, --hand",
        f"evaluate with --hand {trained_hand}, or pass --allow-other-hand to try it on purpose",
    )
    unknown = [name for name in settings.policy_overrides if not hasattr(policy_cfg, name)]
    require(
        not unknown,
        f"policy type {policy_cfg.type!r} has no config fields {unknown}",
        f"{settings.policy_path}, --policy-overrides",
        "name fields of the checkpoint's config.json",
    )
    for task in settings.tasks:
        check_policy_reads_env(policy_cfg, _env_config(settings, policy_cfg, task), settings.policy_path)
    out = Path(settings.output_dir)
    (out / "videos").mkdir(parents=True, exist_ok=True)
    jobs = [(task, i) for task in settings.tasks for i in range(settings.n_episodes)]
    progress = EpisodeProgress(out)
    finished = progress.start(episode_key(settings))
    kept = [finished[job] for job in jobs if job in finished]
    todo = [job for job in jobs if job not in finished]
    if kept:
        logger.info("%d of %d episodes finished before, kept from %s", len(kept), len(jobs), progress.folder)
    workers = max(1, min(settings.workers, len(todo)))
    if workers == 1:
        parts = [_run_episodes(settings, todo)]
    else:
        shards = [todo[w::workers] for w in range(workers)]
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            parts = list(pool.map(_run_episodes, [settings] * workers, shards))
    order = {job: n for n, job in enumerate(jobs)}
    episodes = sorted(chain(kept, *parts), key=lambda e: order[(e["task"], e["episode"])])

    summary = summarize(episodes, settings.tasks)
    summary["settings"] = {k: str(v) if isinstance(v, Path) else v for k, v in asdict(settings).items()}
    summary["policy_type"] = policy_cfg.type
    (out / "episodes.json").write_text(json.dumps(episodes) + "\n")
    (out / "funnel.json").write_text(json.dumps(summary, indent=2) + "\n")
    progress.clear()
    logger.info("eval written to %s", out)
    return summary


def environment_state_layout(policy_cfg) -> str:
    """The env's `environment_state` layout a policy reads: "task" when it reads the 16 task-agnostic values
    (no task's robosuite `object-state` has 16: Lift 13, Stack 29, PickPlaceCan / Nut 21), else "object"."""
    feature = policy_cfg.input_features.get(OBS_ENV_STATE)
    return "task" if feature is not None and tuple(feature.shape) == (len(TASK_STATE_NAMES),) else "object"


def _env_config(settings: EvalSettings, policy_cfg, task: str):
    from lerobot_index.envs.configs import RobosuiteDexEnvConfig

    overrides = {
        "environment_state": environment_state_layout(policy_cfg),
        # a policy that reads no camera gets a state-only env: nothing is rendered but the videos
        "use_cameras": bool(policy_cfg.image_features),
        **settings.env_overrides,
    }
    return RobosuiteDexEnvConfig(
        task=task,
        hand=settings.hand,
        image_size=_image_size(policy_cfg),
        episode_length=settings.episode_length,
        **overrides,
    )


def check_policy_reads_env(policy_cfg, env_cfg, policy_path) -> None:
    """Fail before any rollout if the policy reads a vector the env gives in another size (or not at all).

    A policy trained with one task's environment state (Lift: 13 values) evaluated on another task (Stack: 29)
    would otherwise die mid-rollout in a matrix product. Cameras are exempt: the env renders them at the
    policy's size.
    """
    from lerobot.envs.utils import env_to_policy_features

    env_features = env_to_policy_features(env_cfg)
    for key, feature in policy_cfg.input_features.items():
        if feature.type is FeatureType.VISUAL:
            continue
        given = env_features.get(key)
        if given is None:
            raise ValueError(
                f"policy {policy_path} reads {key!r}, which the {env_cfg.type} {env_cfg.task} env does not "
                f"give (it gives {sorted(env_features)})"
            )
        if tuple(given.shape) != tuple(feature.shape):
            raise ValueError(
                f"policy {policy_path} reads {key!r} of shape {tuple(feature.shape)}, but the {env_cfg.type} "
                f"{env_cfg.task} env gives shape {tuple(given.shape)}; a policy trained on one task's "
                f"environment state cannot run on a task whose state has another size"
            )


def _run_episodes(settings: EvalSettings, jobs: list[tuple[str, int]]) -> list[dict]:
    """The records of the (task, episode index) `jobs`, in order; videos and recordings written."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.envs.factory import make_env_pre_post_processors
    from lerobot.policies.factory import make_policy, make_pre_post_processors
    from lerobot.scripts.lerobot_eval import rollout
    from lerobot.utils.io_utils import write_video

    import lerobot_index  # noqa: F401  (also in a spawned worker)

    if settings.torch_threads is not None:
        torch.set_num_threads(settings.torch_threads)
    out = Path(settings.output_dir)
    path = Path(settings.policy_path).resolve()
    policy_cfg = PreTrainedConfig.from_pretrained(path)
    policy_cfg.pretrained_path = path
    policy_cfg.device = settings.device or ("cuda" if torch.cuda.is_available() else "cpu")
    for name, value in settings.policy_overrides.items():  # names checked by evaluate_policy
        setattr(policy_cfg, name, value)

    episodes: list[dict] = []
    progress = EpisodeProgress(out)
    policy = preprocessor = postprocessor = None
    for task in dict.fromkeys(task for task, _ in jobs):
        env_cfg = _env_config(settings, policy_cfg, task)
        if policy is None:
            policy = make_policy(policy_cfg, env_cfg=env_cfg)
            policy.eval()
            preprocessor, postprocessor = make_pre_post_processors(
                policy_cfg,
                pretrained_path=str(path),
                preprocessor_overrides={
                    "device_processor": {"device": str(policy.config.device)},
                    "rename_observations_processor": {"rename_map": {}},
                },
            )
        env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=policy_cfg)
        vec = env_cfg.make_vector_env()
        instruction = vec.call("task_description")[0]
        intent = (
            HandIntent.from_preprocessor(preprocessor, instruction, settings.hand)
            if settings.max_recordings > 0
            else None
        )
        try:
            for i in tqdm([i for t, i in jobs if t == task], desc=f"eval {task}"):
                seed = settings.seed + i
                env_seed = settings.seed if settings.same_initial_state else seed
                frames: list[np.ndarray] = []
                gammas: list[dict] = []
                want_video = i < settings.max_videos
                want_recording = i < settings.max_recordings

                def render(env, frames=frames, want_video=want_video):
                    if want_video:
                        frames.append(env.envs[0].render())

                autocast = (
                    torch.autocast(device_type=policy.config.device) if policy_cfg.use_amp else nullcontext()
                )
                # Seeded per episode: the policy's sampling noise is the same wherever this episode is
                # evaluated (e.g. at every offset of the γ̂ timing sweep).
                torch.manual_seed(seed)
                with torch.no_grad(), autocast:
                    data = rollout(
                        vec,
                        policy,
                        env_preprocessor=env_pre,
                        env_postprocessor=env_post,
                        preprocessor=preprocessor,
                        postprocessor=postprocessor,
                        seeds=[env_seed],
                        return_observations=want_recording,
                        render_callback=render,
                        predicted_latents_callback=_step_callback(
                            gammas, vec, settings.skip_unread_renders and not (want_video or want_recording)
                        ),
                    )
                finished = vec.call("pop_finished_episodes")[0]
                if len(finished) != 1:
                    raise RuntimeError(
                        f"{task} seed {seed}: expected one finished episode, got {len(finished)}"
                    )
                record = {**finished[0], "episode": i, "policy_seed": seed, "gamma_chunks": gammas}
                if want_video and frames:
                    video = out / "videos" / task / f"eval_episode_{i}.mp4"
                    video.parent.mkdir(parents=True, exist_ok=True)
                    write_video(video, np.stack(frames[:-1] if len(frames) > 1 else frames), fps=env_cfg.fps)
                    record["video"] = str(video.relative_to(out))
                if want_recording:
                    rrd = out / "recordings" / task / f"eval_episode_{i}.rrd"
                    images, states, actions = rollout_arrays(data, len(record["steps"]))
                    record_rollout(
                        rrd,
                        record,
                        images,
                        states,
                        actions,
                        intent,
                        env_cfg.fps,
                        instruction,
                        settings.hand,
                        str(path),
                    )
                    record["recording"] = str(rrd.relative_to(out))
                progress.add(record)
                episodes.append(record)
        finally:
            vec.close()
    return episodes


def summarize(episodes: list[dict], tasks: list[str]) -> dict:
    """Funnel per task and pooled over all tasks, from integer counts (see `pooled_funnel`), with each
    rate's 95 % Wilson interval (`CI95`)."""

    return {
        "per_task": {t: funnel_with_intervals([e for e in episodes if e["task"] == t]) for t in tasks},
        "pooled": funnel_with_intervals(episodes),
        "seeds": {t: [e["seed"] for e in episodes if e["task"] == t] for t in tasks},
    }


def record_policy_rollout(
    policy_path: Path,
    output: Path,
    task: str = "Lift",
    seed: int = EVAL_SEED,
    hand: str = "fdh6",
    episode_length: int | None = None,
    device: str | None = None,
) -> dict:
    """One seeded `lerobot-index eval` episode (env seed and policy noise `seed`) recorded to `output`;
    returns its eval record."""
    with tempfile.TemporaryDirectory(prefix="index_viz_") as tmp:
        evaluate_policy(
            EvalSettings(
                policy_path=Path(policy_path),
                output_dir=Path(tmp),
                tasks=[task],
                hand=hand,
                n_episodes=1,
                seed=seed,
                max_videos=0,
                max_recordings=1,
                episode_length=episode_length,
                device=device,
            )
        )
        (record,) = json.loads((Path(tmp) / "episodes.json").read_text())
        output = Path(output)
        output.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(Path(tmp) / record.pop("recording"), output)
    return record
