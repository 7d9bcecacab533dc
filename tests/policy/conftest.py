"""A tiny dataset of the data contract with the env's policy features, built once per test session."""

import pytest


@pytest.fixture(scope="session")
def policy_dataset(tmp_path_factory):
    """LeRobotDataset: 3 episodes x 24 frames, global + wrist 32² cameras, state, hand history."""
    from tests.helpers import make_hand_dataset

    root = tmp_path_factory.mktemp("index_policy") / "dataset"
    return make_hand_dataset(root, repo_id="local/index_policy", image_size=32, policy_features=True)
