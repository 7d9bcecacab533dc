"""Each private LeRobot name InDex relies on (`lerobot_index.lerobot_api`) still does what InDex needs.

A LeRobot upgrade that renames or changes one of them fails here, naming it, instead of deep inside a
training run.
"""

from __future__ import annotations

import lerobot
import pytest
import torch
from packaging.version import Version

from lerobot_index import lerobot_api


def test_the_installed_lerobot_is_in_the_range_the_adapter_was_checked_against():
    checked = Version(lerobot_api.CHECKED_LEROBOT_VERSION)
    installed = Version(lerobot.__version__)
    assert (installed.major, installed.minor) == (checked.major, checked.minor)
    assert installed >= checked


def test_gym_settings_make_the_instruction_the_task_description():
    from lerobot_index.envs.configs import RobosuiteDexEnvConfig

    config = RobosuiteDexEnvConfig(task="Lift")
    settings = lerobot_api.gym_settings(config, "lift the red cube")
    assert settings["type"] == "gym"
    assert settings["task"] == "Lift"
    kwargs = settings["kwargs"]
    assert kwargs["gym_id"] == config.gym_id
    assert kwargs["instruction"] == "lift the red cube"
    assert kwargs["gym_kwargs"] == config.gym_kwargs


@pytest.mark.parametrize("name", ["DDPM", "DDIM"])
def test_noise_scheduler_is_diffusers_with_the_given_schedule(name):
    scheduler = lerobot_api.make_noise_scheduler(
        name,
        num_train_timesteps=50,
        beta_start=1e-4,
        beta_end=0.02,
        beta_schedule="squaredcos_cap_v2",
        clip_sample=True,
        clip_sample_range=1.0,
        prediction_type="epsilon",
    )
    assert type(scheduler).__name__ == f"{name}Scheduler"
    assert scheduler.config.num_train_timesteps == 50
    x = torch.randn(2, 8, 6)
    noisy = scheduler.add_noise(x, torch.randn_like(x), torch.tensor([0, 49]))
    assert noisy.shape == x.shape


def test_make_policy_leaves_the_dataset_metadata_where_the_processor_reads_it(policy_dataset):
    from lerobot.policies.factory import make_policy

    from lerobot_index.configuration_index import IndexConfig
    from tests.policy.factories import SMALL

    config = IndexConfig(device="cpu", push_to_hub=False, **SMALL)
    make_policy(config, ds_meta=policy_dataset.meta)
    assert lerobot_api.runtime_dataset_meta(config) is policy_dataset.meta
    assert lerobot_api.runtime_dataset_meta(IndexConfig()) is None


def test_pi05_sizes_apply_while_building_and_are_put_back():
    import lerobot.policies.pi05.modeling_pi05 as pi05
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.pi05.configuration_pi05 import PI05Config

    from lerobot_index.policy.backbones.pi05 import TINY_GEMMA, TINY_SIGLIP

    before = pi05.get_gemma_config, pi05.CONFIG_MAPPING
    cameras = ["observation.images.global", "observation.images.wrist"]
    config = PI05Config(device="cpu", dtype=torch.float32, push_to_hub=False, image_resolution=(32, 32))
    config.input_features = {key: PolicyFeature(FeatureType.VISUAL, (3, 32, 32)) for key in cameras}
    with lerobot_api.pi05_model_sizes(TINY_GEMMA, TINY_SIGLIP):
        policy = pi05.PI05Policy(config)
    assert (pi05.get_gemma_config, pi05.CONFIG_MAPPING) == before
    pw = policy.model.paligemma_with_expert
    assert pw.paligemma.config.text_config.hidden_size == TINY_GEMMA["width"]
    assert pw.paligemma.config.vision_config.hidden_size == TINY_SIGLIP["hidden_size"]
    assert pw.gemma_expert.config.num_hidden_layers == TINY_GEMMA["depth"]

    # Images are resized to π0.5's resolution, scaled to [-1, 1], and a missing camera is masked out.
    images, masks = lerobot_api.pi05_preprocess_images(policy, {cameras[0]: torch.ones(2, 3, 16, 16)})
    assert [tuple(image.shape) for image in images] == [(2, 3, 32, 32)] * 2
    assert images[0].max() == 1.0 and images[1].max() == -1.0
    assert [mask.tolist() for mask in masks] == [[True, True], [False, False]]

    # The openpi key fixes map an openpi checkpoint's names onto the policy's own.
    state = dict(policy.model.state_dict())
    state["action_time_mlp_in.weight"] = state.pop("time_mlp_in.weight")
    fixed = lerobot_api.pi05_fix_state_dict_keys(policy, state)
    # (the tied lm_head also lands on the token table, under PI05Policy's own `model.` prefix)
    assert {key.removeprefix("model.") for key in fixed} == set(policy.model.state_dict())

    lerobot_api.use_eager_attention(pw.paligemma.model.language_model)
    assert pw.paligemma.model.language_model.config._attn_implementation == "eager"
