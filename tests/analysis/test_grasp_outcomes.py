"""How grasped episodes fail (`lerobot-index compare`'s "After the grasp"): released vs still held."""

from lerobot_index.analysis.grasp_outcomes import grasp_outcome, markdown, outcomes_table


def _episode(task, grasp_flags, grasped=True, succeeded=False):
    return {
        "task": task,
        "funnel": {"grasped": grasped, "succeeded": succeeded},
        "steps": [{"step": i, "grasp": g} for i, g in enumerate(grasp_flags)],
    }


def test_a_grasped_failure_is_released_or_held_by_its_last_step_only():
    assert grasp_outcome(_episode("Lift", [False, True, True, False])) == "released"
    assert grasp_outcome(_episode("Lift", [False, True, False, True])) == "held"  # regrasped before the end
    assert grasp_outcome(_episode("Lift", [True, True], succeeded=True)) is None
    assert grasp_outcome(_episode("Lift", [False, True], grasped=False)) is None  # contact, never a hold


def test_the_table_counts_per_task_and_pooled_and_the_share_is_of_all_grasped_episodes():
    episodes = [
        _episode("Lift", [True, False]),
        _episode("Lift", [True, True]),
        _episode("Lift", [True, True], succeeded=True),
        _episode("Stack", [True, False]),
        _episode("Stack", [False], grasped=False),
    ]
    table = outcomes_table({"InDex": episodes})
    assert table["InDex"]["tasks"]["Lift"] == {"grasped": 3, "failed": 2, "released": 1, "held": 1}
    assert table["InDex"]["tasks"]["Stack"] == {"grasped": 1, "failed": 1, "released": 1, "held": 0}
    assert table["InDex"]["pooled"] == {"grasped": 4, "failed": 3, "released": 2, "held": 1}
    row = markdown(table).splitlines()[-1]
    assert row.startswith("| InDex | 1 / 1 | 1 / 0 | 2 / 1 | 50.0 [")
