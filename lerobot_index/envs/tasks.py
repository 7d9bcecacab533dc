"""The paper's four tasks on the dexterous GR-1: what is grasped, what is said, how long, how the torso leans.

Task object (what reach and grasp are measured against):
- Lift: the cube. Stack: cubeA, the cube that is picked and stacked on cubeB. PickPlaceCan: the can.
  NutAssemblyRound: the round nut, a ring 10.8 cm across. Its handle site is the target of the environment
  state's reach vector, but the funnel's reach is measured to the nearest point of the nut's geoms: the
  expert (and whatever imitates it) pinches the ring wall, 6-8 cm from the handle site.
Reachability: with the torso upright the right hand falls 13-17 cm short of the table centre, so the env
leans and yaws the torso at reset and holds it there (waist pitch 0.85 rad, yaw 0.6 rad for Lift and Stack:
the right shoulder roll sits at its limit when reaching toward the midline).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskSpec:
    name: str
    """Task id used in configs ("Lift") and robosuite env name."""
    instruction: str
    """Language instruction given to the policy (the dataset's `task` string)."""
    object_name: str
    """Name of the task object's MujocoObject in the robosuite model (its contact geoms define a grasp)."""
    reach_site: str | None
    """Site whose position is the object point (the environment state's reach vector points at it); None
    means the object's root body position."""
    horizon: int
    """Default episode length in control steps at 30 Hz."""
    torso_yaw: float = 0.6
    """Waist yaw (rad) set at reset and held."""
    torso_pitch: float = 0.85
    """Waist pitch, forward lean (rad), set at reset and held."""
    reach_to_surface: bool = False
    """The funnel's reach measured to the nearest point of the object's contact geoms (boxes) instead of to
    the object point: for an object too large for one point to stand for it."""
    object_state_dim: int = 0
    """Size of robosuite's `object-state` observable for this task on the two-armed GR-1 (the env's
    `environment_state` in the "object" layout; checked against robosuite by the tests)."""

    def environment_state_dim(self, layout: str) -> int:
        """Size of the env's `environment_state` in `layout` (see `ENVIRONMENT_STATE_LAYOUTS`)."""
        return len(TASK_STATE_NAMES) if check_environment_state(layout) == "task" else self.object_state_dim


EVAL_SEED = 1000
"""First episode seed of an evaluation: scripted demonstrations are collected from seed 0 on, so seeds from
here on are unseen by the policies trained on them (a handful of tasks' demos use a few hundred seeds)."""

VALIDATION_SEED = 2000
"""First episode seed of the validation rollouts that choose a checkpoint: disjoint from the demonstrations'
seeds and from the `EVAL_SEED` episodes the chosen checkpoint is then reported on."""


TASK_STATE_PARTS = (
    ("object_pos", "xyz"),
    ("object_quat", "xyzw"),
    ("reach", "xyz"),
    ("goal_pos", "xyz"),
    ("object_to_goal", "xyz"),
)
"""The parts of the "task" layout, in order, with their axes."""
TASK_STATE_NAMES = tuple(f"{part}_{axis}" for part, axes in TASK_STATE_PARTS for axis in axes)
"""One name per value of the "task" layout (`DexSim.task_state()`): the same 16 on every task."""
ENVIRONMENT_STATE_LAYOUTS = {
    "object": "robosuite's `object-state` observable (its size and meaning differ per task)",
    "task": "the task-agnostic state: object pose, reach vector, goal and object-to-goal, base frame",
}
"""Layouts of `observation.environment_state`."""


def check_environment_state(layout: str) -> str:
    if layout not in ENVIRONMENT_STATE_LAYOUTS:
        raise ValueError(
            f"unknown environment_state layout {layout!r}; one of {', '.join(ENVIRONMENT_STATE_LAYOUTS)}"
        )
    return layout


TASKS: dict[str, TaskSpec] = {
    t.name: t
    for t in (
        TaskSpec("Lift", "lift the red cube", "cube", None, horizon=200, object_state_dim=13),
        # Stack's horizon leaves time to go back for a cube dropped in the carry or fallen off cubeB (a second
        # try takes 110-150 steps).
        TaskSpec(
            "Stack", "stack the red cube on the green cube", "cubeA", None, horizon=500, object_state_dim=29
        ),
        TaskSpec(
            "PickPlaceCan",
            "pick up the can and place it in its bin",
            "Can",
            None,
            horizon=400,
            object_state_dim=21,
        ),
        # The nut and the round peg both lie right of the midline: less waist yaw turns the right shoulder
        # toward them (with the wrist turned, the grip site reaches y -0.27 within 4 mm at yaw 0.3 and stops
        # 3.5 cm short at 0.6).
        TaskSpec(
            "NutAssemblyRound",
            "put the round nut on the round peg",
            "RoundNut",
            "RoundNut_handle_site",
            400,
            torso_yaw=0.3,
            reach_to_surface=True,
            object_state_dim=21,
        ),
    )
}


def get_task(name: str) -> TaskSpec:
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}")
    return TASKS[name]
