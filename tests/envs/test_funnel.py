import pytest

from lerobot_index.envs.funnel import EpisodeFunnel, FunnelTracker, pooled_funnel


def _run(trace, hold=30):
    tracker = FunnelTracker(hold)
    infos = [tracker.update(*step) for step in trace]
    return tracker.episode, infos


def test_a_hold_one_step_short_of_the_threshold_is_no_grasp():
    episode, infos = _run([(True, True, False)] * 29 + [(True, False, False)] * 5)
    assert not episode.grasped and not any(i["grasp_held"] for i in infos)


def test_a_hold_of_exactly_the_threshold_is_a_grasp_starting_at_its_first_step():
    episode, infos = _run([(True, False, False)] * 4 + [(True, True, False)] * 30)
    assert episode.grasped
    assert episode.first_grasp_step == 4 and episode.first_grasp_held_step == 33
    assert infos[-1]["grasp_held"] and not infos[-2]["grasp_held"]


def test_interrupted_contact_restarts_the_hold_count():
    episode, _ = _run([(True, True, False)] * 20 + [(True, False, False)] + [(True, True, False)] * 29)
    assert not episode.grasped


def test_a_reach_after_a_grasp_still_counts_once():
    trace = (
        [(False, True, False)] * 30
        + [(True, True, False)] * 3
        + [(False, True, False)] * 3
        + [(True, True, False)]
    )
    episode, _ = _run(trace)
    assert episode.grasped and episode.first_reach_step == 30
    pooled = pooled_funnel([episode])
    assert pooled["counts"]["reach"] == 1 and pooled["counts"]["reach_and_grasp"] == 1


def test_first_success_step_is_kept():
    episode, _ = _run([(True, True, False)] * 40 + [(True, True, True)] * 2)
    assert episode.first_success_step == 40 and episode.succeeded


def test_pooled_rates_come_from_integer_counts_rounded_once():
    episodes = (
        [EpisodeFunnel(1, 5, 34, 50)] * 2  # reach, grasp, task
        + [EpisodeFunnel(1, 5, 34, None)]  # reach, grasp
        + [EpisodeFunnel(1, None, None, None)] * 3  # reach only
        + [EpisodeFunnel()]  # nothing
    )
    p = pooled_funnel(episodes)
    assert p["counts"] == {
        "episodes": 7,
        "reach": 6,
        "grasp": 3,
        "task": 2,
        "reach_and_grasp": 3,
        "grasp_and_task": 2,
    }
    assert (
        p["SR_reach"] == round(6 / 7, 4)
        and p["SR_grasp"] == round(3 / 7, 4)
        and p["SR_task"] == round(2 / 7, 4)
    )
    assert p["P(G|R)"] == 0.5 and p["P(T|G)"] == round(2 / 3, 4)


def test_pooled_rates_over_dict_records_equal_those_over_objects():
    episodes = [EpisodeFunnel(1, 5, 34, 50), EpisodeFunnel(2, None, None, None), EpisodeFunnel()]
    assert pooled_funnel([e.to_dict() for e in episodes]) == pooled_funnel(episodes)


def test_conditional_rate_without_condition_events_is_none_not_a_division_error():
    p = pooled_funnel([EpisodeFunnel()])
    assert p["P(G|R)"] is None and p["P(T|G)"] is None and p["SR_reach"] == 0.0


def test_hold_steps_must_be_positive():
    with pytest.raises(ValueError):
        FunnelTracker(0)
