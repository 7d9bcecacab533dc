"""`lerobot-index eval` options that change the evaluated env."""

from __future__ import annotations

import json

from lerobot_index.cli import main


def _first_hand_state(checkpoint, out, *flags: str) -> list[float]:
    args = ["eval", "--policy-path", str(checkpoint), "--output-dir", str(out), "--n-episodes", "1"]
    assert main([*args, "--episode-length", "2", "--max-videos", "0", "--device", "cpu", *flags]) == 0
    return json.loads((out / "episodes.json").read_text())[0]["steps"][0]["hand_q"]


def test_ready_hand_flag_starts_the_evaluated_episodes_with_the_thumb_opposed(index_checkpoint, tmp_path):
    open_start = _first_hand_state(index_checkpoint, tmp_path / "open")
    ready_start = _first_hand_state(index_checkpoint, tmp_path / "ready", "--ready-hand")
    # thumb rotation (last joint) after one control step: the open hand has barely begun to turn it
    assert open_start[5] < 0.5 < 1.4 < ready_start[5]


def test_global_camera_fovy_flag_renders_the_global_camera_at_that_field_of_view(
    index_checkpoint, tmp_path, monkeypatch
):
    from lerobot_index.envs.dex_sim import DexSim

    fovy_by_camera = {}
    render = DexSim.render_camera

    def recording_render(self, camera, size, fovy=None):
        fovy_by_camera.setdefault(camera, set()).add(fovy)
        return render(self, camera, size, fovy)

    monkeypatch.setattr(DexSim, "render_camera", recording_render)
    _first_hand_state(index_checkpoint, tmp_path / "zoom", "--global-camera-fovy", "25")
    assert fovy_by_camera == {"agentview": {25.0}, "robot0_eye_in_right_hand": {None}}


def _checkpoint_reading_lift_environment_state(directory):
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.factory import make_pre_post_processors
    from lerobot.utils.constants import OBS_ENV_STATE

    from lerobot_index.envs.tasks import get_task
    from lerobot_index.modeling_index import IndexPolicy
    from tests.policy.factories import small_config

    config = small_config()
    lift_size = get_task("Lift").object_state_dim
    config.input_features[OBS_ENV_STATE] = PolicyFeature(FeatureType.ENV, (lift_size,))
    policy = IndexPolicy(config)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=None)
    for part in (policy, pre, post):
        part.save_pretrained(directory)
    return directory


def test_eval_of_a_policy_whose_environment_state_has_another_task_size_fails_before_any_rollout(
    tmp_path, monkeypatch, capsys
):
    import re

    import pytest

    from lerobot_index.analysis import evaluate

    checkpoint = _checkpoint_reading_lift_environment_state(tmp_path / "lift_policy")
    monkeypatch.setattr(evaluate, "_run_episodes", lambda *a: pytest.fail("a rollout started"))
    args = ["eval", "--policy-path", str(checkpoint), "--output-dir", str(tmp_path / "out")]
    args += ["--tasks", "Stack", "--n-episodes", "1", "--device", "cpu"]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert re.search(r"^error: .*observation\.environment_state.*\(13,\).*Stack.*\(29,\)", err), err


def _config_reading_environment_state(size):
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.utils.constants import OBS_ENV_STATE

    from tests.policy.factories import small_config

    config = small_config()
    config.input_features[OBS_ENV_STATE] = PolicyFeature(FeatureType.ENV, (size,))
    return config


def test_eval_gives_a_policy_reading_the_task_layout_the_task_state_on_every_task(tmp_path):
    from lerobot_index.analysis.evaluate import EvalSettings, _env_config, check_policy_reads_env
    from lerobot_index.envs.tasks import TASK_STATE_NAMES, TASKS

    config = _config_reading_environment_state(len(TASK_STATE_NAMES))
    config.save_pretrained(tmp_path)
    settings = EvalSettings(policy_path=tmp_path, output_dir=tmp_path)
    for task in TASKS:
        env_cfg = _env_config(settings, config, task)
        assert env_cfg.environment_state == "task", task
        check_policy_reads_env(config, env_cfg, tmp_path)  # no size mismatch on any task


def test_eval_gives_a_policy_reading_robosuite_s_object_state_the_object_layout(tmp_path):
    from lerobot_index.analysis.evaluate import EvalSettings, _env_config
    from lerobot_index.envs.tasks import get_task

    config = _config_reading_environment_state(get_task("Lift").object_state_dim)
    config.save_pretrained(tmp_path)
    settings = EvalSettings(policy_path=tmp_path, output_dir=tmp_path)
    assert _env_config(settings, config, "Lift").environment_state == "object"


def test_policy_overrides_flag_samples_the_decoder_with_the_given_scheduler_and_steps(
    index_checkpoint, tmp_path, monkeypatch
):
    from lerobot_index.policy.hand_decoder import DiffusionHandDecoder

    used = set()
    sampler = DiffusionHandDecoder.sampler

    def recording_sampler(self):
        scheduler = sampler(self)
        used.add((type(scheduler).__name__, len(scheduler.timesteps)))
        return scheduler

    monkeypatch.setattr(DiffusionHandDecoder, "sampler", recording_sampler)
    _first_hand_state(
        index_checkpoint,
        tmp_path / "ddim",
        "--policy-overrides",
        "noise_scheduler=DDIM,num_inference_steps=3",
    )
    assert used == {("DDIMScheduler", 3)}
    settings = json.loads((tmp_path / "ddim" / "funnel.json").read_text())["settings"]
    assert settings["policy_overrides"] == {"noise_scheduler": "DDIM", "num_inference_steps": 3}
