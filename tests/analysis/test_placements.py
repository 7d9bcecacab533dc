import json

import pytest

from lerobot_index.analysis.placements import outcome, placement_outcomes, plot_placement_outcomes


def _episode(seed, x, y, task="Lift", **flags):
    funnel = {"reached": False, "grasped": False, "succeeded": False, **flags}
    return {"task": task, "seed": seed, "initial": {"object_pos": [x, y, 0.83]}, "funnel": funnel}


@pytest.fixture
def eval_dir(tmp_path):
    episodes = [
        _episode(1000, 0.028, -0.021),
        _episode(1001, -0.014, 0.027, reached=True, grasped=True, succeeded=True),
        _episode(1002, -0.015, 0.015, reached=True, grasped=True),
        _episode(1003, 0.02, 0.01, reached=True),
        _episode(1000, 0.01, 0.0, task="Stack", succeeded=True),
    ]
    (tmp_path / "episodes.json").write_text(json.dumps(episodes))
    return tmp_path


@pytest.mark.parametrize(
    ("flags", "expected"),
    [
        ({}, "none"),
        ({"reached": True}, "reach"),
        ({"reached": True, "grasped": True}, "grasp"),
        ({"grasped": True}, "grasp"),
        ({"succeeded": True}, "task"),
    ],
)
def test_outcome_is_the_deepest_funnel_event_even_without_the_earlier_ones(flags, expected):
    assert outcome({"reached": False, "grasped": False, "succeeded": False, **flags}) == expected


def test_placement_points_carry_each_rollouts_initial_object_position(eval_dir):
    points = placement_outcomes(eval_dir)
    assert list(points) == ["Lift", "Stack"]
    assert [(p["seed"], p["x"], p["y"], p["outcome"]) for p in points["Lift"]] == [
        (1000, 0.028, -0.021, "none"),
        (1001, -0.014, 0.027, "task"),
        (1002, -0.015, 0.015, "grasp"),
        (1003, 0.02, 0.01, "reach"),
    ]


def test_placement_plot_is_decodable_and_its_counts_match_the_records(eval_dir, tmp_path):
    import matplotlib.image

    counts = plot_placement_outcomes(eval_dir, tmp_path / "placements.png")
    assert counts == {
        "Lift": {"task": 1, "grasp": 1, "reach": 1, "none": 1},
        "Stack": {"task": 1, "grasp": 0, "reach": 0, "none": 0},
    }
    image = matplotlib.image.imread(tmp_path / "placements.png")
    assert image.shape[1] > image.shape[0] > 300  # two task panels side by side
    assert image[..., :3].std() > 0.02


def test_placements_cli_prints_the_counts_and_writes_the_plot(eval_dir, tmp_path, capsys):
    from lerobot_index.cli import main

    out = tmp_path / "plots" / "placements.png"
    assert main(["placements", str(eval_dir), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Lift: task 1, grasp 1, reach 1, none 1" in printed
    assert out.stat().st_size > 10_000
