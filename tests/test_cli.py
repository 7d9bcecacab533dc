import json

import pytest

from lerobot_index.cli import main


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--quick", "--output-dir", str(out)]) == 0
    return out


def test_demo_quick_runs_what_exists_and_reports_what_is_missing(demo_dir):
    tmp_path = demo_dir
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["stages"]["hand_intent"]["status"] == "done"
    assert (tmp_path / "hand_intent" / "aperture_gamma.png").stat().st_size > 10_000
    assert report["stages"]["collect"]["summary"]["demos"] == 3
    assert (tmp_path / "collect" / "lift_fdh6.hdf5").is_file()
    assert report["stages"]["convert"]["summary"]["episodes"] == 3
    assert (tmp_path / "convert" / "dataset" / "meta" / "index_intent.json").is_file()
    statuses = {s["status"] for s in report["stages"].values()}
    assert statuses <= {"done", "done (cached)", "not implemented yet"}


def test_demo_rerun_skips_finished_stages(demo_dir):
    main(["demo", "--quick", "--output-dir", str(demo_dir)])
    report = json.loads((demo_dir / "report.json").read_text())
    assert {report["stages"][s]["status"] for s in ("hand_intent", "collect", "convert")} == {"done (cached)"}


def test_hands_lists_every_hand_model(capsys):
    assert main(["hands"]) == 0
    out = capsys.readouterr().out
    assert "fdh6" in out and "inspire" in out and "FourierRightHand" in out


def test_annotate_cli_writes_an_annotated_copy(tmp_path):
    from tests.helpers import make_hand_dataset

    make_hand_dataset(tmp_path / "src", episodes=2, length=12)
    code = main(
        [
            "annotate",
            "--repo-id",
            "local/index_test",
            "--root",
            str(tmp_path / "src"),
            "--output-dir",
            str(tmp_path / "out"),
        ]
    )
    assert code == 0
    assert (tmp_path / "out" / "meta" / "index_intent.json").is_file()
