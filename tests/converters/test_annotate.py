import hashlib

import numpy as np
import pytest
from lerobot_index.converters.annotate import annotate_dataset

from lerobot_index.intent import IntentBounds, IntentCalibration, get_hand_model
from tests.helpers import TASKS, make_hand_dataset


def _tree_hash(root):
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    root = tmp_path_factory.mktemp("src") / "ds"
    make_hand_dataset(root)
    return root


@pytest.fixture(scope="module")
def annotated(source, tmp_path_factory):
    before = _tree_hash(source)
    result = annotate_dataset(
        "local/index_test", source, tmp_path_factory.mktemp("out") / "ds", progress=False
    )
    return result, before


def test_annotated_gamma_equals_an_independent_computation_per_task(source, annotated):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    result, _ = annotated
    ds = LeRobotDataset("local/index_test_intent", root=result.root, video_backend="pyav")
    table = ds.hf_dataset.with_format("numpy")
    actions = np.asarray(table["action"], dtype=np.float64)
    tasks = ds.meta.tasks
    task_of = {int(i): t for t, i in zip(tasks.index, tasks["task_index"], strict=True)}
    d = get_hand_model("fdh6").aperture(actions[:, 6:12])
    stored_gamma = np.asarray(table["index.gamma"]).reshape(-1)
    for i, task in task_of.items():
        mask = np.asarray(table["task_index"]) == i
        lo, hi = np.percentile(d[mask], [2, 98])
        expected = np.clip((hi - d[mask]) / (hi - lo), 0, 1)
        np.testing.assert_allclose(stored_gamma[mask], expected, atol=1e-5)
        assert result.calibration.bounds[task].d_min == pytest.approx(lo)
    np.testing.assert_allclose(np.asarray(table["index.aperture"]).reshape(-1), d, atol=1e-6)


def test_annotation_writes_the_calibration_and_stats_for_the_new_columns(annotated):
    import json

    result, _ = annotated
    cal = IntentCalibration.load(result.root)
    assert set(cal.bounds) == {*TASKS, "*"} and cal.hand == "fdh6" and "percentiles" in cal.method
    stats = json.loads((result.root / "meta" / "stats.json").read_text())
    assert 0.0 <= stats["index.gamma"]["min"][0] < stats["index.gamma"]["max"][0] <= 1.0
    assert stats["index.aperture"]["mean"][0] > 0


def test_annotation_never_modifies_the_source_dataset(source, annotated):
    _, before = annotated
    assert _tree_hash(source) == before


def test_annotated_copy_keeps_the_videos_and_loads_frames(annotated):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    result, _ = annotated
    ds = LeRobotDataset("local/index_test_intent", root=result.root, video_backend="pyav")
    item = ds[5]
    assert item["observation.images.global"].shape == (3, 32, 32)
    assert 0.0 <= float(item["index.gamma"]) <= 1.0


def test_gamma_rises_monotonically_along_each_demos_closing_phase(annotated):
    result, _ = annotated
    length = 24
    for ep in range(3):
        g = result.gamma[ep * length : (ep + 1) * length]
        closing = g[int(0.4 * length) : int(0.7 * length) + 1]
        assert np.all(np.diff(closing) >= -1e-9) and closing[-1] > closing[0]


def test_explicit_bounds_are_used_as_given(source, tmp_path):
    result = annotate_dataset(
        "local/index_test", source, tmp_path / "ds", bounds=IntentBounds(0.03, 0.2), progress=False
    )
    np.testing.assert_allclose(result.gamma, np.clip((0.2 - result.aperture) / 0.17, 0, 1), atol=1e-9)
    assert result.calibration.method.startswith("explicit")


def test_output_inside_the_source_is_refused(source):
    with pytest.raises(ValueError, match="outside the source"):
        annotate_dataset("local/index_test", source, source / "annotated", progress=False)


def test_hand_slice_beyond_the_action_names_the_dataset_and_field(source, tmp_path):
    with pytest.raises(ValueError, match=r"field 'action'"):
        annotate_dataset("local/index_test", source, tmp_path / "x", hand_slice=(8, 14), progress=False)
