import json

import pytest

from lerobot_index.cli import main


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--quick", "--output-dir", str(out)]) == 0
    return out


def test_demo_quick_runs_every_stage(demo_dir):
    report = json.loads((demo_dir / "report.json").read_text())
    assert list(report["stages"]) == [
        "hand_intent",
        "collect",
        "convert",
        "train_stage1",
        "train_stage2",
        "eval",
        "report",
    ]
    assert {s["status"] for s in report["stages"].values()} == {"done"}
    assert report["stages"]["collect"]["summary"]["demos"] == 3
    assert report["stages"]["convert"]["summary"]["episodes"] == 3


def test_demo_quick_writes_every_artefact_of_the_report(demo_dir):
    import matplotlib.image

    for plot in (
        "hand_intent/aperture_gamma.png",
        "report/funnel.png",
        "report/gamma_traces.png",
        "report/contact_aligned.png",
        "report/placements.png",
    ):
        image = matplotlib.image.imread(demo_dir / plot)
        assert image.shape[0] > 200 and image[..., :3].std() > 0.02, plot
    assert (demo_dir / "report" / "demo_episode_0.rrd").stat().st_size > 10_000
    assert (demo_dir / "eval" / "recordings" / "Lift" / "eval_episode_0.rrd").stat().st_size > 10_000
    assert list((demo_dir / "eval" / "videos" / "Lift").glob("*.mp4"))
    assert (demo_dir / "train_stage2" / "train" / "checkpoints" / "last" / "pretrained_model").is_dir()
    index = (demo_dir / "index.md").read_text()
    for link in (
        "report/funnel.png",
        "report/contact_aligned.png",
        "report/placements.png",
        "report/demo_episode_0.rrd",
        "eval/recordings/Lift/eval_episode_0.rrd",
        ".mp4",
    ):
        assert link in index


def test_demo_quick_report_numbers_agree_with_the_per_episode_records(demo_dir):
    episodes = json.loads((demo_dir / "eval" / "episodes.json").read_text())
    table = json.loads((demo_dir / "report" / "funnel_table.json").read_text())
    pooled = table["InDex (tiny)"]["pooled"]["counts"]
    assert pooled["episodes"] == len(episodes)
    for event, key in (("reach", "reached"), ("grasp", "grasped"), ("task", "succeeded")):
        assert pooled[event] == sum(bool(e["funnel"][key]) for e in episodes)
    stages = json.loads((demo_dir / "report.json").read_text())["stages"]
    assert stages["eval"]["summary"]["Lift"]["counts"] == pooled
    outcomes = stages["report"]["summary"]["outcomes_by_task"]["Lift"]
    assert sum(outcomes.values()) == len(episodes)
    assert outcomes["task"] == pooled["task"]


def test_demo_policy_is_trained_on_the_cube_pose_from_its_dataset(demo_dir):
    info = json.loads((demo_dir / "convert" / "dataset" / "meta" / "info.json").read_text())
    assert info["features"]["observation.environment_state"]["names"][:3] == [
        "cube_pos_0",
        "cube_pos_1",
        "cube_pos_2",
    ]
    stage2 = demo_dir / "train_stage2" / "train" / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((stage2 / "config.json").read_text())
    assert config["use_environment_state"] and "observation.environment_state" in config["input_features"]


def test_demo_rerun_skips_finished_stages(demo_dir):
    main(["demo", "--quick", "--output-dir", str(demo_dir)])
    report = json.loads((demo_dir / "report.json").read_text())
    assert {s["status"] for s in report["stages"].values()} == {"done (cached)"}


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


def test_convert_names_a_camera_fovy_that_is_not_role_equals_degrees(tmp_path, capsys):
    with pytest.raises(SystemExit, match="--camera-fovy: 'global=wide'"):
        main(
            [
                "convert",
                "x.hdf5",
                "--repo-id",
                "me/x",
                "--root",
                str(tmp_path / "ds"),
                "--camera-fovy",
                "global=wide",
            ]
        )
