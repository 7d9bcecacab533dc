"""A scripted episode against the env's funnel metrics: the metrics see what the expert does."""

import numpy as np
import pytest

from lerobot_index.envs.funnel import REACH_TOLERANCE_M
from lerobot_index.experts.episodes import make_expert_env, run_expert_episode
from tests.experts.test_nut_assembly_expert import SUCCEEDING_SEED as NUT_SUCCEEDING_SEED


@pytest.mark.parametrize(("task", "seed"), [("Lift", 0), ("NutAssemblyRound", NUT_SUCCEEDING_SEED)])
def test_a_successful_scripted_episode_passes_reach_grasp_and_task_in_order(task, seed):
    env = make_expert_env(task)
    try:
        recording = run_expert_episode(env, seed=seed)
        funnel = env.funnel.episode
        assert recording.success and funnel.reached and funnel.grasped and funnel.succeeded
        assert funnel.first_reach_step <= funnel.first_grasp_held_step
        assert funnel.first_grasp_step < funnel.first_success_step
        assert max(step["contacts"] for step in env._episode_steps) >= 2  # thumb and fingers on the object
    finally:
        env.close()


def _box_samples(sim, geom_id: int, spacing: float = 1e-3) -> np.ndarray:
    """World points on a grid filling one of the object's box geoms."""
    model, data = sim.env.sim.model, sim.env.sim.data
    axes = [np.linspace(-h, h, max(2, int(np.ceil(2 * h / spacing)) + 1)) for h in model.geom_size[geom_id]]
    local = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return data.geom_xpos[geom_id] + local @ data.geom_xmat[geom_id].reshape(3, 3).T


def test_the_nuts_reach_is_measured_to_the_nearest_point_of_the_nut_not_to_its_handle(monkeypatch):
    env = make_expert_env("NutAssemblyRound")
    try:
        env.reset(seed=0)
        sim = env.sim
        nut = np.concatenate([_box_samples(sim, g) for g in sorted(sim._object_geom_ids)])
        centre = sim.env.sim.data.xpos[sim.object_body_id].copy()
        handle = sim.object_point()
        up, side = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
        over_the_far_wall = 2 * centre - handle + 0.02 * up  # opposite the handle, 2 cm up
        probes = [centre, over_the_far_wall, handle + 0.04 * side, centre + 0.3 * up]
        for probe in probes:
            monkeypatch.setattr(sim, "grasp_point", lambda probe=probe: probe)
            nearest = np.linalg.norm(nut - probe, axis=-1).min()
            assert sim.reach_distance() == pytest.approx(nearest, abs=1e-3)
        # over the wall opposite the handle the hand has reached the nut, though the handle is ~12 cm away
        monkeypatch.setattr(sim, "grasp_point", lambda: over_the_far_wall)
        assert sim.reach_distance() < REACH_TOLERANCE_M < np.linalg.norm(over_the_far_wall - handle)
    finally:
        env.close()
