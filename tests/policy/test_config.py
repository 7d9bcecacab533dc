import json

import pytest
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import get_policy_class

from lerobot_index.configuration_index import IndexConfig
from tests.policy.factories import small_config


def test_get_policy_class_resolves_index_by_lerobots_naming_rule():
    from lerobot_index.modeling_index import IndexPolicy

    assert get_policy_class("index") is IndexPolicy


def test_config_round_trips_through_config_json(tmp_path):
    config = small_config(stage="2", use_gamma=False, gamma_shift=-3, noise_scheduler="DDIM")
    config._save_pretrained(tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["type"] == "index"
    loaded = PreTrainedConfig.from_pretrained(tmp_path)
    assert isinstance(loaded, IndexConfig)
    assert loaded == config


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("stage", "3"),
        ("head", "pi0"),
        ("hand_decoder", "transformer"),
        ("noise_scheduler", "PNDM"),
        ("decoder_prediction_type", "v_prediction"),
        ("n_action_steps", 9),
        ("gamma_label_smoothing", 0.5),
        ("decoder_down_dims", (8, 16, 32, 64)),
        ("num_inference_steps", 101),
    ],
)
def test_invalid_value_raises_value_error_naming_it(field, value):
    with pytest.raises(ValueError, match=field):
        IndexConfig(device="cpu", **{field: value})


def test_baseline_heads_refuse_a_second_stage():
    with pytest.raises(ValueError, match="native"):
        IndexConfig(device="cpu", head="native", stage="2")


def test_integer_stage_is_normalised_to_its_string():
    assert IndexConfig(device="cpu", stage=2).stage == "2"
