import json

import numpy as np
import pytest
import torch

from lerobot_index.intent import ALL_TASKS, IntentBounds, IntentCalibration, get_hand_model


def test_gamma_is_zero_at_open_reference_and_one_at_grasp_reference():
    hand = get_hand_model("fdh6")
    open_q = hand.normalized_to_joints(np.array([-1, -1, -1, -1, -1, 1.0]))
    grasp_q = hand.normalized_to_joints(np.array([0.1, 0.1, 0.1, 0.1, 0.1, 1.0]))
    bounds = IntentBounds.from_references(hand, open_q, grasp_q)
    assert bounds.gamma(hand.aperture(open_q)) == pytest.approx(0.0, abs=1e-9)
    assert bounds.gamma(hand.aperture(grasp_q)) == pytest.approx(1.0, abs=1e-9)


def test_gamma_is_clipped_to_unit_interval():
    g = IntentBounds(0.05, 0.15).gamma(np.array([0.0, 0.05, 0.10, 0.15, 0.30]))
    np.testing.assert_allclose(g, [1.0, 1.0, 0.5, 0.0, 0.0])


def test_gamma_matches_the_formula_for_torch_and_numpy_alike():
    b = IntentBounds(0.02, 0.18)
    d = np.random.default_rng(0).uniform(0.0, 0.2, 100)
    expected = np.clip((0.18 - d) / (0.18 - 0.02), 0, 1)
    np.testing.assert_allclose(b.gamma(d), expected)
    np.testing.assert_allclose(b.gamma(torch.from_numpy(d)).numpy(), expected)


def test_gamma_rises_monotonically_along_a_closing_phase():
    """A demonstration's closing phase: open pre-shape -> grasp pose, linearly in joint space."""
    hand = get_hand_model("fdh6")
    pre = np.array([-1, -1, -1, -1, -0.6, 1.0])
    grasp = np.array([0.05, 0.05, 0.05, 0.05, 0.1, 1.0])
    s = np.linspace(0, 1, 30)[:, None]
    d = hand.aperture(hand.normalized_to_joints(pre + s * (grasp - pre)))
    g = IntentBounds.from_apertures(d, 0, 100).gamma(d)
    assert np.all(np.diff(g) > 0)
    assert g[0] == 0.0 and g[-1] == 1.0


@pytest.mark.parametrize(("d_min", "d_max"), [(0.1, 0.1), (0.2, 0.1), (np.nan, 0.1), (0.01, np.inf)])
def test_degenerate_or_non_finite_bounds_are_an_error(d_min, d_max):
    with pytest.raises(ValueError):
        IntentBounds(d_min, d_max)


def test_calibrating_from_constant_apertures_is_an_error_not_a_nan():
    with pytest.raises(ValueError, match="degenerate"):
        IntentBounds.from_apertures(np.full(50, 0.07))


def test_nan_apertures_are_rejected():
    with pytest.raises(ValueError, match="NaN"):
        IntentBounds(0.01, 0.1).gamma(np.array([0.05, np.nan]))


def test_percentile_bounds_ignore_a_few_outlier_frames():
    d = np.concatenate([np.linspace(0.05, 0.12, 1000), [0.0, 0.5]])
    b = IntentBounds.from_apertures(d, 2, 98)
    assert 0.05 <= b.d_min < 0.052 and 0.118 < b.d_max <= 0.12


def test_calibration_round_trips_through_the_gamma_feature_entry():
    cal = IntentCalibration.from_task_apertures(
        "fdh6", "gr1_fdh6", {"lift": np.linspace(0.05, 0.12, 50), "stack": np.linspace(0.04, 0.13, 80)}
    )
    features = {
        "index.gamma": {"dtype": "float32", "shape": [1], "names": ["gamma"], "info": cal.feature_info()}
    }
    loaded = IntentCalibration.from_features(json.loads(json.dumps(features)), "ds")
    assert loaded.bounds == cal.bounds and loaded.hand == "fdh6" and loaded.embodiment == "gr1_fdh6"
    assert loaded.bounds_for("unseen task") == cal.bounds[ALL_TASKS]


def test_a_gamma_column_without_its_calibration_is_an_error_and_no_column_is_none():
    features = {"index.gamma": {"dtype": "float32", "shape": [1], "names": ["gamma"]}}
    with pytest.raises(ValueError, match=r"data/lift: field 'index\.gamma' has no γ calibration.*annotate"):
        IntentCalibration.from_features(features, "data/lift")
    assert IntentCalibration.from_features({"action": {"dtype": "float32"}}, "data/lift") is None


def test_load_names_a_folder_that_is_not_a_dataset(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"info\.json"):
        IntentCalibration.load(tmp_path)
