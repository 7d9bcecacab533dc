"""A tiny dataset of the data contract with the env's policy features, built once per test session."""

import pytest


@pytest.fixture(scope="session")
def policy_dataset(tmp_path_factory):
    """LeRobotDataset: 3 episodes x 24 frames, global + wrist 32² cameras, state, hand history."""
    from tests.helpers import make_hand_dataset

    root = tmp_path_factory.mktemp("index_policy") / "dataset"
    return make_hand_dataset(root, repo_id="local/index_policy", image_size=32, policy_features=True)


@pytest.fixture(scope="session")
def vla_assets(tmp_path_factory):
    """Miniature tokenizer and SmolVLM written locally: nothing is downloaded."""
    from lerobot_index.policy.backbones import miniature

    root = tmp_path_factory.mktemp("vla_assets")
    return {
        "tokenizer": miniature.save_tokenizer(root / "tokenizer"),
        "smolvlm": miniature.save_smolvlm(root / "smolvlm"),
    }


@pytest.fixture(params=["pi05", "smolvla"])
def vla(request, vla_assets):
    """(backbone name, IndexConfig overrides) of a miniature VLA backbone."""
    from tests.policy.factories import vla_overrides

    return request.param, vla_overrides(request.param, vla_assets)
