"""A small, untrained InDex checkpoint saved as lerobot-train saves one (policy + processors)."""

import pytest


@pytest.fixture(scope="session")
def index_checkpoint(tmp_path_factory):
    from lerobot.policies.factory import make_pre_post_processors

    from tests.policy.factories import small_policy

    directory = tmp_path_factory.mktemp("index_ckpt")
    policy = small_policy()
    pre, post = make_pre_post_processors(policy.config, dataset_stats=None)
    policy.save_pretrained(directory)
    pre.save_pretrained(directory)
    post.save_pretrained(directory)
    return directory
