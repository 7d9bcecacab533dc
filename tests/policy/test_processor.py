"""make_index_pre_post_processors: LeRobot's steps, the γ step before the normaliser, its calibration."""

import torch
from lerobot.policies.factory import make_pre_post_processors

from lerobot_index.intent import IntentBounds, IntentCalibration
from lerobot_index.intent.processor import INDEX_GAMMA_TARGET, IntentProcessorStep
from lerobot_index.processor_index import reference_calibration
from tests.policy.factories import small_config


def _raw_batch():
    g = torch.Generator().manual_seed(0)
    action = torch.zeros(2, 8, 12)
    action[..., :6] = 0.01 * torch.randn(2, 8, 6, generator=g)
    action[..., 6:] = torch.rand(2, 8, 6, generator=g) * 0.8  # rad
    return {
        "observation.images.global": torch.rand(2, 3, 32, 32),
        "observation.images.wrist": torch.rand(2, 3, 32, 32),
        "observation.state": torch.randn(2, 12),
        "observation.hand_history": torch.randn(2, 18),
        "action": action,
        "task": ["lift the red cube"] * 2,
    }


def _stats():
    stat = {
        "mean": torch.zeros(12),
        "std": torch.ones(12) * 2,
        "min": -torch.ones(12) * 3,
        "max": torch.ones(12) * 3,
    }
    return {"action": stat}


def test_preprocessor_holds_the_steps_lerobot_overrides_by_name():
    pre, post = make_pre_post_processors(small_config(), dataset_stats=_stats())
    names = [getattr(s, "_registry_name", None) for s in pre.steps]
    for name in ("rename_observations_processor", "device_processor", "normalizer_processor"):
        assert name in names
    assert names.index("index_intent_processor") < names.index("normalizer_processor")
    assert "unnormalizer_processor" in [getattr(s, "_registry_name", None) for s in post.steps]


def test_gamma_target_is_computed_from_the_physical_hand_joints():
    pre, _ = make_pre_post_processors(small_config(), dataset_stats=_stats())
    raw = _raw_batch()
    out = pre(dict(raw))
    step = IntentProcessorStep.from_calibration(reference_calibration("fdh6"))
    torch.testing.assert_close(out[INDEX_GAMMA_TARGET], step.gamma(raw["action"], raw["task"]).float())
    assert not torch.allclose(out["action"], raw["action"])  # normalised after the γ step


def test_the_datasets_calibration_wins_over_the_hand_references(policy_dataset):
    from types import SimpleNamespace

    bounds = IntentBounds(0.05, 0.12)
    calibration = IntentCalibration("fdh6", "gr1_fdh6", {"*": bounds}, "test")
    gamma = {"dtype": "float32", "shape": (1,), "names": ["gamma"], "info": calibration.feature_info()}
    meta = SimpleNamespace(
        root=policy_dataset.root, features={**policy_dataset.meta.features, "index.gamma": gamma}
    )
    pre, _ = make_pre_post_processors(small_config(), dataset_stats=_stats(), dataset_meta=meta)
    step = next(s for s in pre.steps if isinstance(s, IntentProcessorStep))
    assert step.bounds_for("any task") == bounds


def test_without_a_calibration_the_hand_references_bound_gamma():
    pre, _ = make_pre_post_processors(small_config(), dataset_stats=_stats())
    step = next(s for s in pre.steps if isinstance(s, IntentProcessorStep))
    expected = reference_calibration("fdh6").bounds["*"]
    assert step.bounds_for("any task") == expected and expected.d_max - expected.d_min > 0.1


def test_variants_without_gamma_have_no_gamma_step():
    for overrides in ({"use_gamma": False}, {"head": "native"}, {"head": "direct_projection"}):
        pre, _ = make_pre_post_processors(small_config(**overrides), dataset_stats=_stats())
        assert not any(isinstance(s, IntentProcessorStep) for s in pre.steps)
