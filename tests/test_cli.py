import argparse
import json
from pathlib import Path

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


def test_the_default_demo_is_the_state_track_end_to_end(demo_dir):
    """Nothing but the recorded rollouts is rendered: the dataset has no camera, the policy reads none, and
    the trained checkpoint carries the state track's decoder recipe."""
    info = json.loads((demo_dir / "convert" / "dataset" / "meta" / "info.json").read_text())
    assert not [key for key, f in info["features"].items() if f["dtype"] in ("image", "video")]
    stage2 = demo_dir / "train_stage2" / "train" / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((stage2 / "config.json").read_text())
    assert not [key for key in config["input_features"] if key.startswith("observation.images")]
    assert config["decoder_prediction_type"] == "sample" and config["noise_scheduler"] == "DDIM"


def test_a_demo_rerun_with_another_track_is_refused_before_any_work(demo_dir, capsys):
    before = {p: p.stat().st_mtime for p in demo_dir.rglob(".done")}
    assert main(["demo", "--quick", "--track", "pixels", "--output-dir", str(demo_dir)]) == 1
    assert "another configuration" in capsys.readouterr().err
    assert {p: p.stat().st_mtime for p in demo_dir.rglob(".done")} == before


def test_demo_rerun_skips_finished_stages(demo_dir):
    assert main(["demo", "--quick", "--output-dir", str(demo_dir)]) == 0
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
    from lerobot_index.intent import IntentCalibration

    assert IntentCalibration.load(tmp_path / "out").hand == "fdh6"


def test_convert_names_a_camera_fovy_that_is_not_role_equals_degrees(tmp_path, capsys):
    with pytest.raises(SystemExit):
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
    assert "argument --camera-fovy: 'global=wide' is not role=degrees" in capsys.readouterr().err


def test_presets_lists_each_shipped_preset_with_a_path_lerobot_train_can_parse(capsys):
    from lerobot.configs.train import TrainPipelineConfig
    from lerobot_index.policies_configs import preset_names

    assert main(["presets"]) == 0
    listed = dict(line.split() for line in capsys.readouterr().out.splitlines())
    assert sorted(listed) == preset_names() and "index_full_stage1" in listed
    assert main(["presets", "--path", "index_full_stage1"]) == 0
    path = capsys.readouterr().out.strip()
    assert path == listed["index_full_stage1"]
    config = json.loads(Path(path).read_text())
    assert config["policy"]["type"] == "index"
    assert TrainPipelineConfig.__dataclass_fields__.keys() >= config.keys()
    assert main(["presets", "--path", "no_such_preset"]) == 2
    assert "index_full_stage1" in capsys.readouterr().err


def test_convert_and_eval_flags_take_their_defaults_and_help_from_the_settings_dataclasses(tmp_path):
    from lerobot_index.converters.convert import ConvertOptions

    from lerobot_index.analysis.evaluate import EvalSettings
    from lerobot_index.cli import build_parser
    from lerobot_index.cli_options import given_options

    parser = build_parser()
    convert = ["convert", "a.hdf5", "--repo-id", "me/x", "--root", str(tmp_path / "ds")]
    args = parser.parse_args(convert)
    assert ConvertOptions(**given_options(args, ConvertOptions)) == ConvertOptions("me/x", tmp_path / "ds")
    args = parser.parse_args([*convert, "--no-videos", "--cameras", "none", "--episodes", "0:3", "--resume"])
    options = ConvertOptions(**given_options(args, ConvertOptions))
    assert (options.use_videos, options.cameras, options.episodes, options.resume) == (
        False,
        {},
        [0, 1, 2],
        True,
    )

    (tmp_path / "policy").mkdir()
    (tmp_path / "policy" / "config.json").write_text("{}")
    args = parser.parse_args(
        ["eval", "--policy-path", str(tmp_path / "policy"), "--output-dir", str(tmp_path)]
    )
    assert EvalSettings(**given_options(args, EvalSettings)) == EvalSettings(tmp_path / "policy", tmp_path)
    args = parser.parse_args(
        ["eval", "--policy-path", str(tmp_path / "policy"), "--output-dir", "o", "--tasks", "Lift, Stack"]
    )
    assert EvalSettings(**given_options(args, EvalSettings)).tasks == ["Lift", "Stack"]

    subcommands = parser._subparsers._group_actions[0].choices
    for name in ("convert", "eval"):
        flags = [a for a in subcommands[name]._actions if a.option_strings and a.dest != "help"]
        assert flags and all(a.help for a in flags), [a.dest for a in flags if not a.help]


def test_key_values_read_json_values_keep_text_and_round_trip():
    from lerobot_index.cli_options import format_key_values, parse_key_values

    pairs = parse_key_values("noise_scheduler=DDPM, num_inference_steps=100,dims=[64, 128],film=true")
    assert pairs == {"noise_scheduler": "DDPM", "num_inference_steps": 100, "dims": [64, 128], "film": True}
    assert parse_key_values(format_key_values(pairs)) == pairs
    with pytest.raises(argparse.ArgumentTypeError, match="name=value"):
        parse_key_values("num_inference_steps")


def test_eval_refuses_an_override_of_a_field_the_policy_lacks_before_any_rollout(
    tmp_path, monkeypatch, capsys
):
    from lerobot_index.analysis import evaluate
    from tests.policy.factories import small_policy

    small_policy().save_pretrained(tmp_path / "policy")
    monkeypatch.setattr(evaluate, "_run_episodes", lambda *a: pytest.fail("a rollout started"))
    args = ["eval", "--policy-path", str(tmp_path / "policy"), "--output-dir", str(tmp_path / "out")]
    assert main([*args, "--policy-overrides", "num_inference_step=100", "--device", "cpu"]) == 1
    err = capsys.readouterr().err
    assert "num_inference_step" in err and "--policy-overrides" in err and err.count("\n") == 1, err
