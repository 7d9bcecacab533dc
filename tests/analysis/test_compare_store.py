"""`lerobot-index compare --results-dir`: a comparison longer than one sitting goes on from the records of
its finished steps alone (no data, no checkpoints), redoing only what a step still to run needs."""

import json
import os

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lerobot_index.analysis.compare import CompareConfig, Comparison, ResultsStore, Step, dataset_fingerprint
from lerobot_index.experts.demo_hdf5 import COMPLETE_MARK

TINY = "compare_tiny"


def _record(folder, **summary):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "run.json").write_text(json.dumps({"status": "done", "wall_s": 1.0, "summary": summary}))
    (folder / ".done").write_text("{}")


def _store_with(tmp_path, folders):
    """A results store of the tiny config with these steps finished, and a fresh output folder using it."""
    store = tmp_path / "store"
    comparison = Comparison(CompareConfig.load(TINY), tmp_path / "out", results_dir=store)
    store.mkdir()
    (store / "config.json").write_text(comparison.config_text)
    for folder in folders:
        _record(store / folder)
    comparison.import_store()
    return comparison


def _folders(steps):
    return [s.folder for s in steps]


def _fake_checkpoint(comparison, name, stage, step):
    checkpoints = comparison.run_dir(name) / f"train_stage{stage}" / "train" / "checkpoints"
    (checkpoints / f"{step:06d}" / "pretrained_model").mkdir(parents=True)
    os.symlink(f"{step:06d}", checkpoints / "last")


def test_steps_recorded_in_the_store_are_not_run_again(tmp_path):
    everything = _folders(Comparison(CompareConfig.load(TINY), tmp_path).steps())
    _, to_run = _store_with(tmp_path, everything).plan()
    assert to_run == []


def test_a_recorded_stage1_is_retrained_when_a_stage2_still_to_run_needs_its_checkpoint(tmp_path):
    comparison = _store_with(tmp_path, ["data/collect_Lift", "data/convert", "runs/index_full/train_stage1"])
    _, to_run = comparison.plan(["index_full"])
    assert _folders(to_run) == [
        "data/collect_Lift",  # the dataset is not on this machine either
        "data/convert",
        "runs/index_full/train_stage1",
        "runs/index_full/train_stage2",
        "runs/index_full/select",
        "runs/index_full/eval",
        "sweep_gamma",
    ]


def test_recorded_steps_that_no_step_to_run_needs_stay_skipped(tmp_path):
    full = [
        "runs/index_full/train_stage1",
        "runs/index_full/train_stage2",
        "runs/index_full/select",
        "runs/index_full/eval",
        "sweep_gamma",
    ]
    comparison = _store_with(tmp_path, ["data/collect_Lift", "data/convert", *full])
    selected, to_run = comparison.plan(["act"])
    assert _folders(to_run) == [
        "data/collect_Lift",
        "data/convert",
        "runs/act/train_stage1",
        "runs/act/select",
        "runs/act/eval",
    ]
    assert not set(full) & set(_folders(selected))


def _fake_dataset(comparison, episodes):
    (comparison.dataset_root / "meta").mkdir(parents=True)
    (comparison.dataset_root / "meta" / "info.json").write_text(json.dumps({"total_episodes": episodes}))


def _fake_demo_file(comparison, task, complete, interrupted=0):
    with h5py.File(comparison.demo_file(task), "w") as f:
        for i in range(complete + interrupted):
            demo = f.create_group(f"data/demo_{i + 1}")
            if i < complete:
                demo.attrs[COMPLETE_MARK] = 10


def test_a_present_dataset_is_not_rebuilt_for_a_new_run(tmp_path):
    comparison = _store_with(tmp_path, ["data/collect_Lift", "data/convert"])
    _fake_dataset(comparison, sum(t.demos for t in comparison.config.tasks))
    _, to_run = comparison.plan(["act"])
    assert _folders(to_run) == ["runs/act/train_stage1", "runs/act/select", "runs/act/eval"]


def test_a_dataset_short_of_episodes_is_rebuilt(tmp_path):
    comparison = _store_with(tmp_path, ["data/collect_Lift", "data/convert"])
    _fake_dataset(comparison, sum(t.demos for t in comparison.config.tasks) - 1)
    _, to_run = comparison.plan(["act"])
    assert _folders(to_run)[:2] == ["data/collect_Lift", "data/convert"]


def test_a_demo_file_left_short_by_a_killed_collect_is_collected_again(tmp_path):
    comparison = _store_with(tmp_path, ["data/collect_Lift", "data/convert"])
    (task,) = comparison.config.tasks
    comparison.demo_file(task).parent.mkdir(parents=True, exist_ok=True)  # the imported record is there
    _fake_demo_file(comparison, task, complete=task.demos - 1, interrupted=1)
    assert _folders(comparison.plan(["act"])[1])[:2] == ["data/collect_Lift", "data/convert"]
    _fake_demo_file(comparison, task, complete=task.demos)
    assert _folders(comparison.plan(["act"])[1])[0] == "data/convert"


def test_a_half_trained_local_checkpoint_is_not_the_finished_stage(tmp_path):
    comparison = _store_with(tmp_path, ["runs/index_full/train_stage1"])
    _fake_checkpoint(comparison, "index_full", 1, step=1)  # of 3 updates
    assert not comparison.stage_trained("index_full", 1)


def test_the_last_checkpoint_of_a_finished_stage_counts_as_present(tmp_path):
    comparison = _store_with(tmp_path, ["runs/index_full/train_stage1"])
    _fake_checkpoint(comparison, "index_full", 1, step=comparison.config.steps_stage1)
    assert comparison.stage_trained("index_full", 1)


def test_a_store_of_another_configuration_is_refused(tmp_path):
    store = tmp_path / "store"
    store.mkdir()
    (store / "config.json").write_text("{}\n")
    comparison = Comparison(CompareConfig.load(TINY), tmp_path / "out", results_dir=store)
    with pytest.raises(ValueError, match="records another configuration"):
        comparison.run()


def test_unknown_runs_are_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match="'acts'"):
        Comparison(CompareConfig.load(TINY), tmp_path).plan(["acts"])


def test_export_keeps_records_and_leaves_out_checkpoints_datasets_videos_and_demos(tmp_path):
    out, store = tmp_path / "out", ResultsStore(tmp_path / "store")
    (out / "runs/act/eval/videos").mkdir(parents=True)
    (out / "config.json").write_text("{}")
    _record(out / "runs/act/eval")
    (out / "runs/act/eval/episodes.json").write_text("[]")
    (out / "runs/act/eval/videos/ep0.mp4").write_bytes(b"x")
    (out / "runs/act/train_stage1/train/checkpoints").mkdir(parents=True)
    _record(out / "runs/act/train_stage1")
    (out / "runs/act/train_stage1/train/checkpoints/model.safetensors").write_bytes(b"x")
    _record(out / "data/collect_Lift")
    (out / "data/collect_Lift/Lift_fdh6.hdf5").write_bytes(b"x")
    for folder in ("runs/act/eval", "runs/act/train_stage1", "data/collect_Lift"):
        store.export(out, folder)
    kept = {str(p.relative_to(store.root)) for p in store.root.rglob("*") if p.is_file()}
    assert kept == {
        "config.json",
        *(
            f"{f}/{n}"
            for f in ("runs/act/eval", "runs/act/train_stage1", "data/collect_Lift")
            for n in ("run.json", ".done")
        ),
        "runs/act/eval/episodes.json",
    }


def test_a_record_over_the_size_limit_comes_back_byte_identical_from_its_compressed_copy(tmp_path):
    out, store = tmp_path / "out", ResultsStore(tmp_path / "store")
    (out / "config.json").parent.mkdir(parents=True)
    (out / "config.json").write_text("{}")
    _record(out / "runs/act/eval")
    episodes = json.dumps([{"seed": i, "steps": list(range(i % 60))} for i in range(40_000)]).encode()
    assert len(episodes) > ResultsStore.MAX_BYTES
    (out / "runs/act/eval/episodes.json").write_bytes(episodes)
    store.export(out, "runs/act/eval")
    assert not (store.root / "runs/act/eval/episodes.json").exists()
    fresh = tmp_path / "fresh"
    assert store.import_records(fresh, ["runs/act/eval"]) == ["runs/act/eval"]
    assert (fresh / "runs/act/eval/episodes.json").read_bytes() == episodes
    assert not list(fresh.rglob(f"*{ResultsStore.PACKED}"))


def _finished_eval(out, episodes=b"[]"):
    _record(out / "runs/act/eval")
    (out / "config.json").write_text("{}")
    (out / "runs/act/eval/episodes.json").write_bytes(episodes)


def test_an_export_cut_off_midway_leaves_no_finished_record(tmp_path, monkeypatch):
    import lerobot_index.analysis.compare.store as store_module

    out, store = tmp_path / "out", ResultsStore(tmp_path / "store")
    _finished_eval(out)
    copy = store_module.shutil.copy2

    def killed_at_run_json(source, target):
        if source.name == "run.json":
            raise KeyboardInterrupt
        return copy(source, target)

    monkeypatch.setattr(store_module.shutil, "copy2", killed_at_run_json)
    with pytest.raises(KeyboardInterrupt):
        store.export(out, "runs/act/eval")
    assert not (store.root / "runs/act/eval/.done").exists()
    assert store.import_records(tmp_path / "fresh", ["runs/act/eval"]) == []


def test_a_step_finished_here_but_missing_from_the_store_is_exported_on_the_next_run(tmp_path):
    comparison = _store_with(tmp_path, ["data/collect_Lift"])
    _finished_eval(comparison.out)
    store = comparison.store.root
    assert not (store / "runs/act/eval/.done").exists()  # killed after the step, before its export
    comparison.import_store()  # what every `run` starts with
    assert (store / "runs/act/eval/.done").is_file()
    assert (store / "runs/act/eval/episodes.json").read_bytes() == b"[]"


def test_a_redone_step_leaves_none_of_its_old_record_in_the_store(tmp_path):
    out, store = tmp_path / "out", ResultsStore(tmp_path / "store")
    large = json.dumps([{"seed": i, "steps": list(range(i % 60))} for i in range(40_000)]).encode()
    _finished_eval(out, large)
    store.export(out, "runs/act/eval")  # stored compressed
    _finished_eval(out, b"[]")  # redone, now small enough to store as it is
    store.export(out, "runs/act/eval")
    fresh = tmp_path / "fresh"
    store.import_records(fresh, ["runs/act/eval"])
    assert (fresh / "runs/act/eval/episodes.json").read_bytes() == b"[]"


def test_a_rebuilt_dataset_with_other_actions_is_refused():
    convert = Step("data/convert", run=lambda d: {})
    with pytest.raises(RuntimeError, match="differs from the one the recorded runs trained on"):
        Comparison._check_reproduced(
            convert, {"summary": {"fingerprint": "a"}}, {"summary": {"fingerprint": "b"}}
        )


def _write_dataset(root, actions, timestamps):
    (root / "data" / "chunk-000").mkdir(parents=True, exist_ok=True)
    table = pa.table(
        {
            "episode_index": [0] * len(actions),
            "frame_index": list(range(len(actions))),
            "timestamp": timestamps,
            "action": [list(a) for a in actions],
        }
    )
    pq.write_table(table, root / "data" / "chunk-000" / "file-000.parquet")
    return dataset_fingerprint(root)


def test_dataset_fingerprint_follows_the_actions_and_nothing_else(tmp_path):
    actions = np.arange(24, dtype=np.float32).reshape(2, 12)
    first = _write_dataset(tmp_path / "a", actions, [0.0, 0.05])
    assert _write_dataset(tmp_path / "b", actions, [1.0, 1.05]) == first
    changed = actions.copy()
    changed[1, 3] += 1e-3
    assert _write_dataset(tmp_path / "c", changed, [0.0, 0.05]) != first


def test_what_was_recorded_from_a_stage_that_must_be_retrained_is_redone_with_it(tmp_path):
    full = ["runs/index_full/train_stage1", "runs/index_full/train_stage2", "runs/index_full/select"]
    recorded = ["data/collect_Lift", "data/convert", *full, "runs/index_full/eval", "sweep_gamma"]
    comparison = _store_with(tmp_path, [*recorded, "runs/act/train_stage1"])
    _, to_run = comparison.plan(["index_full_ddim3"])  # evaluates index_full's chosen checkpoint
    # The choice, the evaluation and the sweep were of weights this machine no longer has; ACT's were not.
    assert _folders(to_run) == [
        *recorded[:5],
        "runs/index_full/eval",
        "runs/index_full_ddim3/eval",
        "sweep_gamma",
    ]


class _Retrained:
    """A recorded training stage whose checkpoint is gone, the choice and evaluation recorded from it, and a
    new evaluation of it that makes the stage train again, to `weights` (a digest)."""

    STEPS = ("runs/act/train_stage1", "runs/act/select", "runs/act/eval")
    NEW = "runs/act/eval_again"

    def __init__(self, tmp_path, monkeypatch, recorded_weights, weights):
        import lerobot_index.analysis.compare.pipeline as pipeline

        monkeypatch.setattr(pipeline, "write_report", lambda comparison: {})
        self.comparison = Comparison(CompareConfig.load(TINY), tmp_path / "out")
        self.ran = []
        train, select, evaluate = self.STEPS
        self.comparison.steps = lambda: [
            Step(train, self._run(train, weights_sha256=weights), present=lambda: False),
            Step(select, self._run(select), needs=(train,)),
            Step(evaluate, self._run(evaluate), needs=(train, select)),
            Step(self.NEW, self._run(self.NEW), needs=(train, select)),
        ]
        summaries = [{"weights_sha256": recorded_weights} if recorded_weights else {}, {"old": 1}, {"old": 1}]
        for folder, summary in zip(self.STEPS, summaries, strict=True):
            _record(self.comparison.out / folder, **summary)
        (self.comparison.out / select / "checkpoint_a" / "funnel.json").parent.mkdir()
        (self.comparison.out / select / "checkpoint_a" / "funnel.json").write_text("{}")

    def _run(self, folder, **summary):
        def run(directory):
            self.ran.append(folder)
            return {"summary": summary or {"old": 0}}

        return run

    def summary(self, folder):
        return json.loads((self.comparison.out / folder / "run.json").read_text())["summary"]


def test_records_from_a_stage_retrained_to_the_same_weights_are_kept(tmp_path, monkeypatch):
    retrained = _Retrained(tmp_path, monkeypatch, recorded_weights="a", weights="a")
    retrained.comparison.run(["act"])
    assert retrained.ran == ["runs/act/train_stage1", _Retrained.NEW]
    assert retrained.summary("runs/act/eval") == {"old": 1}


@pytest.mark.parametrize("recorded_weights", ["a", None], ids=["other-weights", "record-without-digest"])
def test_records_from_a_stage_retrained_to_other_weights_are_redone_from_scratch(
    tmp_path, monkeypatch, recorded_weights
):
    retrained = _Retrained(tmp_path, monkeypatch, recorded_weights=recorded_weights, weights="b")
    retrained.comparison.run(["act"])
    assert retrained.ran == [*_Retrained.STEPS, _Retrained.NEW]
    assert retrained.summary("runs/act/eval") == {"old": 0}
    assert not (
        retrained.comparison.out / "runs/act/select/checkpoint_a"
    ).exists()  # no old validation reused
