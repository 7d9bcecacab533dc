"""Run one scripted episode in the env and record it the way robosuite's own collector does.

`states[t]` is the flattened MuJoCo state *before* `actions[t]`, and `actions[t]` is robosuite's action
vector exactly as passed to `env.step` (robosuite's DataCollectionWrapper + gather_demonstrations_as_hdf5
convention), so `len(states) == len(actions)`. No cameras: the converter renders afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_index.envs.gym_env import RobosuiteDexEnv
from lerobot_index.experts.nut_assembly import NutAssemblyExpert
from lerobot_index.experts.pick_place import PickPlaceCanExpert
from lerobot_index.experts.pinch import StackExpert, TopPinchExpert

EXPERTS = {
    "Lift": TopPinchExpert,
    "Stack": StackExpert,
    "PickPlaceCan": PickPlaceCanExpert,
    "NutAssemblyRound": NutAssemblyExpert,
}
STYLE_STREAM = 0x1DE  # style randomness is a separate stream from robosuite's placement randomness


@dataclass
class EpisodeRecording:
    task: str
    hand: str
    seed: int
    states: np.ndarray
    actions: np.ndarray
    success: bool
    first_success_step: int | None
    model_file: str
    params: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.actions)


def make_expert_env(
    task: str, hand: str = "fdh6", control_freq: int = 30, ready_hand: bool = False
) -> RobosuiteDexEnv:
    if task not in EXPERTS:
        raise ValueError(f"no scripted expert for task {task!r}; available: {', '.join(EXPERTS)}")
    return RobosuiteDexEnv(
        task=task,
        hand=hand,
        use_cameras=False,
        control_freq=control_freq,
        episode_length=10_000,
        terminate_on_success=False,
        ready_hand=ready_hand,
    )


def run_expert_episode(env: RobosuiteDexEnv, seed: int, max_steps: int | None = None) -> EpisodeRecording:
    env.reset(seed=seed)
    sim = env.sim
    expert_class = EXPERTS[env.task]
    # each expert samples its own style type (TopPinchExpert.params_class and its subclasses' extensions)
    params = expert_class.params_class.sample(np.random.default_rng([STYLE_STREAM, seed]), env.hand_name)
    expert = expert_class(sim, params)
    # robosuite's MJCF, the XML this sim was compiled from, not MuJoCo's re-serialisation
    # (`sim.model.get_xml()`, what robosuite's own collector stores): that drops the GR-1 scene's explicit
    # inertials (table 32 -> 70 kg, palms 0.5 -> 0.96 kg when recompiled), so a replay would diverge from
    # the first step. This one recompiles to the same model and replays bit-exactly on the same machine.
    model_file = sim.env.model.get_xml()
    limit = max_steps or round(env.task_spec.horizon * env.control_freq / 30)
    states, actions = [], []
    for _ in range(limit):
        state = sim.env.sim.get_state().flatten()
        action = expert.act()
        _, _, _, _, info = env.step(action)
        states.append(state)
        actions.append(env.last_robosuite_action.copy())
        expert.observe(info["is_success"])
        if expert.done and not (info["grasp"] and not info["grasp_held"]):  # let the funnel decide the hold
            break
    return EpisodeRecording(
        task=env.task,
        hand=env.hand_name,
        seed=seed,
        states=np.asarray(states),
        actions=np.asarray(actions),
        success=sim.is_success() and expert.first_success is not None,
        first_success_step=expert.first_success,
        model_file=model_file,
        params=params.to_dict(),
    )
