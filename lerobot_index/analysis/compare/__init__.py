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

The package: `config.py` (what to compare), `pipeline.py` (the steps and how each runs), `store.py` (the
results store), `report.py` (the table, plot and results files), `claims.py` (the paper's orderings checked
on the bootstrap); the step runner is `lerobot_index.steps`.
"""

from lerobot_index.analysis.compare.config import CompareConfig, RunSpec, TaskData, resolve_config_path
from lerobot_index.analysis.compare.pipeline import Comparison, run_compare
from lerobot_index.analysis.compare.store import ResultsStore, dataset_fingerprint
from lerobot_index.steps import Step

__all__ = [
    "CompareConfig",
    "Comparison",
    "ResultsStore",
    "RunSpec",
    "Step",
    "TaskData",
    "dataset_fingerprint",
    "resolve_config_path",
    "run_compare",
]
