"""`lerobot-index collect`: scripted demonstrations into a robosuite demo.hdf5, parallel and resumable.

Seeds `seed, seed+1, ...` are attempted in order until the file holds `episodes` successful demos (as
robosuite's collector, only successes are stored). Every attempted seed is recorded in the file, so a
rerun after a kill continues where it stopped: no demo lost, none duplicated. With several workers, each
process owns one env and results are written in seed order, so the file does not depend on timing.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from tqdm import tqdm

from lerobot_index.envs.dex_sim import SimConfig, robosuite_make_kwargs
from lerobot_index.experts.demo_hdf5 import DemoFile
from lerobot_index.experts.episodes import EpisodeRecording, make_expert_env, run_expert_episode

logger = logging.getLogger(__name__)
_WORKER_ENV = None
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _init_worker(task: str, hand: str, control_freq: int, ready_hand: bool) -> None:
    import torch

    torch.set_num_threads(1)  # processes share the cores
    global _WORKER_ENV
    _WORKER_ENV = make_expert_env(task, hand, control_freq, ready_hand)


def _run_seed(seed: int) -> EpisodeRecording:
    return run_expert_episode(_WORKER_ENV, seed)


@contextlib.contextmanager
def _single_threaded_children():
    """One BLAS/OpenMP thread per worker: the matrices are tiny, so more threads only contend for the cores
    the worker processes already share."""
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: "1" for k in _THREAD_VARS})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def collect(
    task: str,
    hand: str,
    episodes: int,
    out: str | Path,
    seed: int = 0,
    workers: int = 1,
    control_freq: int = 30,
    max_attempts: int | None = None,
    progress: bool = True,
    ready_hand: bool = False,
) -> dict:
    """Collect until `out` holds `episodes` successful demos; returns the summary (also in the file).

    `ready_hand`: start each episode with the hand pre-shaped (the env's `ready_hand`): better experts, no
    pre-shape wait in the data; a policy trained on them must be evaluated the same way (`lerobot-index eval
    --ready-hand`, `lerobot-eval --env.ready_hand=true`)."""
    env = make_expert_env(task, hand, control_freq, ready_hand)  # the simulator is built on first use
    max_attempts = max_attempts or 3 * episodes
    kwargs = robosuite_make_kwargs(SimConfig(task=task, hand=hand, control_freq=control_freq))
    with DemoFile(out, env.task_spec.name, kwargs, ready_hand) as demos:
        done_seeds = demos.attempted_seeds
        todo = (s for s in range(seed, seed + 100 * max_attempts) if s not in done_seeds)
        budget = max_attempts - len(done_seeds)
        bar = tqdm(
            total=episodes,
            initial=min(demos.num_demos, episodes),
            desc=f"collect {task}",
            disable=not progress,
        )

        def record(ep: EpisodeRecording) -> None:
            demos.record(ep)
            bar.update(1 if ep.success else 0)
            bar.set_postfix(success_rate=f"{demos.success_rate:.2f}", attempted=len(demos.attempted_seeds))

        if workers <= 1:
            while demos.num_demos < episodes and budget > 0:
                record(run_expert_episode(env, next(todo)))
                budget -= 1
        else:
            env.close()
            ctx = multiprocessing.get_context("spawn")
            pool = ProcessPoolExecutor(
                workers, ctx, initializer=_init_worker, initargs=(task, hand, control_freq, ready_hand)
            )
            with _single_threaded_children(), pool:
                pending = []
                while (demos.num_demos < episodes and budget > 0) or pending:
                    # keep the workers busy, but never submit past what can still be needed
                    while (
                        len(pending) < 2 * workers
                        and budget > 0
                        and demos.num_demos < episodes
                        and demos.num_demos + len(pending) < episodes + workers
                    ):
                        pending.append(pool.submit(_run_seed, next(todo)))
                        budget -= 1
                    ep = pending.pop(0).result()  # seed order
                    if demos.num_demos < episodes:
                        record(ep)
        bar.close()
        summary = {
            "task": task,
            "hand": hand,
            "demos": demos.num_demos,
            "attempted": len(demos.attempted_seeds),
            "success_rate": demos.success_rate,
            "ready_hand": ready_hand,
            "file": str(Path(out)),
        }
    env.close()
    logger.info("collected %s", summary)
    return summary
