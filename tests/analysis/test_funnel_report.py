"""`lerobot-index funnel` computes the paper's rates from integer counts (a hand-made case)."""

from __future__ import annotations

import json

import pytest

from lerobot_index.analysis.funnel_report import funnel_table, markdown
from lerobot_index.cli import main


def _episode(task, reached, grasped, succeeded):
    return {
        "task": task,
        "seed": 0,
        "funnel": {"reached": reached, "grasped": grasped, "succeeded": succeeded},
    }


# Lift: 4 episodes, R G T / R G - / R - - / - - -  -> 75 / 50 / 25 %
# Stack: 2 episodes, R - - / R G T                  -> 100 / 50 / 50 %
EPISODES = [
    _episode("Lift", True, True, True),
    _episode("Lift", True, True, False),
    _episode("Lift", True, False, False),
    _episode("Lift", False, False, False),
    _episode("Stack", True, False, False),
    _episode("Stack", True, True, True),
]


@pytest.fixture()
def table():
    return funnel_table({"InDex": EPISODES})["InDex"]


def test_per_task_rates_are_counts_over_that_tasks_episodes(table):
    lift, stack = table["tasks"]["Lift"], table["tasks"]["Stack"]
    assert (lift["SR_reach"], lift["SR_grasp"], lift["SR_task"]) == (0.75, 0.5, 0.25)
    assert (stack["SR_reach"], stack["SR_grasp"], stack["SR_task"]) == (1.0, 0.5, 0.5)


def test_average_is_the_unweighted_mean_of_task_rates(table):
    assert table["average"] == {"SR_reach": 0.875, "SR_grasp": 0.5, "SR_task": 0.375}


def test_conditional_rates_are_pooled_from_integer_counts(table):
    # N_R = 5, N_{R∧G} = 3, N_G = 3, N_{G∧T} = 2
    assert table["pooled"]["P(G|R)"] == 0.6
    assert table["pooled"]["P(T|G)"] == round(2 / 3, 4)


def test_markdown_rounds_once_to_one_decimal_percent_with_wilson_intervals(table):
    text = markdown({"InDex": table})
    row = next(line for line in text.splitlines() if line.startswith("| InDex"))
    assert row == (
        "| InDex | 75.0 / 50.0 / 25.0 [5–70] | 100.0 / 50.0 / 50.0 [9–91] | 87.5 / 50.0 / 37.5 | "
        "60.0 [23–88] | 66.7 [21–94] | 6 |"
    )


def test_every_rate_has_the_wilson_interval_of_its_own_counts(table):
    from lerobot_index.analysis.intervals import wilson_interval

    lift, pooled = table["tasks"]["Lift"], table["pooled"]
    assert lift["CI95"]["SR_reach"] == [round(v, 4) for v in wilson_interval(3, 4)]
    assert pooled["CI95"]["P(G|R)"] == [round(v, 4) for v in wilson_interval(3, 5)]  # N_{R∧G} / N_R
    assert pooled["CI95"]["P(T|G)"] == [round(v, 4) for v in wilson_interval(2, 3)]  # N_{G∧T} / N_G


@pytest.mark.parametrize(
    ("successes", "trials", "low", "high"),
    # Newcombe (1998), Statistics in Medicine 17:857, Table I, method 3 (Wilson score, no correction)
    [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)],
)
def test_wilson_interval_matches_the_published_values(successes, trials, low, high):
    from lerobot_index.analysis.intervals import wilson_interval

    assert [round(v, 4) for v in wilson_interval(successes, trials)] == [low, high]


def test_funnel_cli_writes_table_and_a_decodable_plot(tmp_path):
    import matplotlib.image

    for name, episodes in (("full", EPISODES), ("native", EPISODES[:4])):
        (tmp_path / name).mkdir()
        (tmp_path / name / "episodes.json").write_text(json.dumps(episodes))
    out = tmp_path / "report"
    assert (
        main(
            ["funnel", f"Full={tmp_path / 'full'}", f"Native={tmp_path / 'native'}", "--output-dir", str(out)]
        )
        == 0
    )
    image = matplotlib.image.imread(out / "funnel.png")
    assert image.shape[0] > 200 and image.shape[1] > 600 and image[..., :3].std() > 0.05
    saved = json.loads((out / "funnel_table.json").read_text())
    assert set(saved) == {"Full", "Native"} and "Stack" not in saved["Native"]["tasks"]
