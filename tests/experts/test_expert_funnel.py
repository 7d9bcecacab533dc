"""A scripted episode against the env's funnel metrics: the metrics see what the expert does."""

from lerobot_index.experts.episodes import make_expert_env, run_expert_episode


def test_a_successful_scripted_lift_passes_reach_grasp_and_task_in_order():
    env = make_expert_env("Lift")
    try:
        recording = run_expert_episode(env, seed=0)
        funnel = env.funnel.episode
        assert recording.success and funnel.reached and funnel.grasped and funnel.succeeded
        assert funnel.first_reach_step <= funnel.first_grasp_held_step
        assert funnel.first_grasp_step < funnel.first_success_step
        assert max(step["contacts"] for step in env._episode_steps) >= 2  # thumb and fingers on the cube
    finally:
        env.close()
