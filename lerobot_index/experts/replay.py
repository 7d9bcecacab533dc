"""Replaying a robosuite demo.hdf5 the way robosuite's own `playback_demonstrations_from_hdf5.py` does.

`env_from_file` rebuilds the env from the file's `env_info` alone; `start_demo` loads a demo's MJCF and
first state; `replay_actions` then steps the recorded actions open-loop.
"""

from __future__ import annotations

import json

import h5py
import numpy as np

from lerobot_index.envs.dex_sim import refresh_controllers


def env_from_file(f: h5py.File, **render_kwargs):
    """`suite.make(**env_info)` with the player's rendering options (no rendering by default)."""
    import robosuite as suite

    info = json.loads(f["data"].attrs["env_info"])
    kwargs = {
        "has_renderer": False,
        "has_offscreen_renderer": False,
        "use_camera_obs": False,
        **render_kwargs,
    }
    return suite.make(**{**info, **kwargs})


def start_demo(env, demo: h5py.Group) -> None:
    """reset -> reset_from_xml_string(model_file) -> sim.reset -> set the first recorded state."""
    env.reset()
    env.reset_from_xml_string(demo.attrs["model_file"])
    env.sim.reset()
    env.sim.set_state_from_flattened(demo["states"][0])
    env.sim.forward()
    refresh_controllers(env)  # else the first replayed step starts from the pre-reset pose
    # The recording's controllers were built at its reset, so OSC's nullspace posture is the first state's
    # joints; a rebuilt env's are robosuite's default pose (upright GR-1), which pulls the arm elsewhere.
    for robot in env.robots:
        for part in robot.composite_controller.part_controllers.values():
            part.update_initial_joints(part.joint_pos)


def replay_actions(env, demo: h5py.Group) -> tuple[np.ndarray, bool]:
    """Step the recorded actions from the first state; (max |qpos error| per step, success at the end).

    The error is over the configuration part of the flattened state (`[time, qpos, qvel, ...]`): joint
    angles in rad and free-body positions in m / quaternion components. Velocities are left out: they are
    derived quantities and differ by solver noise that says nothing about where the bodies are.
    """
    states = demo["states"][()]
    actions = demo["actions"][()]
    start_demo(env, demo)
    qpos = slice(1, 1 + env.sim.model.nq)
    errors = np.zeros(len(actions))
    for t, action in enumerate(actions):
        errors[t] = np.abs(env.sim.get_state().flatten()[qpos] - states[t][qpos]).max()
        env.step(action)
    return errors, bool(env._check_success())
