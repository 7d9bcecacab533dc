"""The seed-and-episode bootstrap: its point values are the table's rates, it agrees with Wilson for one
seed, widens with disagreeing seeds, and pairing on episode seeds resolves what two Wilson intervals
cannot."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_index.analysis.bootstrap import AVERAGE, markdown, seed_episode_bootstrap
from lerobot_index.analysis.funnel_report import funnel_table
from lerobot_index.analysis.intervals import wilson_interval

TASKS = ("Lift", "Stack")
EPISODES = 50


def _records(successes: dict[str, np.ndarray]) -> list[dict]:
    """Eval records of one trained policy: per task one success flag per eval seed 1000…, every episode
    reached, and grasped where it succeeded."""
    records = []
    for task, flags in successes.items():
        for i, success in enumerate(flags):
            funnel = {"reached": True, "grasped": bool(success), "succeeded": bool(success)}
            records.append({"task": task, "seed": 1000 + i, "funnel": funnel})
    return records


def _flags(n_success: int, offset: int = 0) -> np.ndarray:
    flags = np.zeros(EPISODES, dtype=bool)
    flags[(offset + np.arange(n_success)) % EPISODES] = True
    return flags


def test_point_values_equal_the_funnel_tables_rates_pooled_over_training_seeds():
    rng = np.random.default_rng(3)
    seeds = [
        _records({t: rng.random(EPISODES) < p for t, p in zip(TASKS, (0.7, 0.3), strict=True)}) for _ in "ab"
    ]
    result = seed_episode_bootstrap({"m": seeds}, reference="m", draws=200)
    table = funnel_table({"m": [e for s in seeds for e in s]})["m"]
    rates = result["rates"]["m"]
    assert rates[AVERAGE]["value"] == pytest.approx(table["average"]["SR_task"], abs=1e-4)
    for task in TASKS:
        assert rates[f"SR_task {task}"]["value"] == pytest.approx(table["tasks"][task]["SR_task"], abs=1e-4)
    assert rates["P(T|G)"]["value"] == pytest.approx(table["pooled"]["P(T|G)"], abs=1e-4)


def test_one_seed_gives_about_the_wilson_interval():
    result = seed_episode_bootstrap({"m": [_records({"Lift": _flags(30)})]}, reference="m")
    low, high = result["rates"]["m"][AVERAGE]["CI95"]
    wilson = wilson_interval(30, EPISODES)
    assert low == pytest.approx(wilson[0], abs=0.03) and high == pytest.approx(wilson[1], abs=0.03)


def test_training_seeds_that_disagree_widen_the_interval_beyond_wilson_on_the_pooled_episodes():
    seeds = [_records({"Lift": _flags(n)}) for n in (10, 25, 40)]
    low, high = seed_episode_bootstrap({"m": seeds}, reference="m")["rates"]["m"][AVERAGE]["CI95"]
    wilson = wilson_interval(75, 3 * EPISODES)
    assert high - low > 1.5 * (wilson[1] - wilson[0])


def test_pairing_on_episode_seeds_resolves_a_difference_that_wilson_intervals_do_not():
    """B succeeds on every episode A does and on 6 more: the two Wilson intervals overlap, the paired
    difference excludes 0."""
    a, b = _flags(25), _flags(31)
    assert (a <= b).all()
    result = seed_episode_bootstrap(
        {"A": [_records({"Lift": a})], "B": [_records({"Lift": b})]}, reference="A"
    )
    assert wilson_interval(31, EPISODES)[0] < wilson_interval(25, EPISODES)[1]
    difference = result["differences"]["B"][AVERAGE]
    assert difference["value"] == pytest.approx(6 / EPISODES)
    assert difference["CI95"][0] > 0
    # the same successes on other episodes: as many more successes, no longer resolved
    shuffled = seed_episode_bootstrap(
        {"A": [_records({"Lift": a})], "B": [_records({"Lift": _flags(31, offset=25)})]}, reference="A"
    )
    assert shuffled["differences"]["B"][AVERAGE]["CI95"][0] < 0


def test_a_method_against_itself_differs_by_exactly_nothing():
    seeds = [_records({"Lift": _flags(20), "Stack": _flags(5)})]
    result = seed_episode_bootstrap({"A": seeds, "A again": seeds}, reference="A", draws=500)
    assert all(d["value"] == 0 and d["CI95"] == [0, 0] for d in result["differences"]["A again"].values())


def test_the_markdown_marks_only_differences_whose_interval_excludes_zero():
    a, b = _flags(25), _flags(31)
    methods = {"A": [_records({"Lift": a})], "B": [_records({"Lift": b})], "C": [_records({"Lift": a})]}
    text = markdown(seed_episode_bootstrap(methods, reference="A"), ["Lift"])
    rows = {line.split(" | ")[0].strip("| "): line for line in text.splitlines() if line.startswith("| ")}
    assert f"{AVERAGE} in %" in text
    assert "**+12.0**" in rows["B"] and "**" not in rows["C"] and "reference" in rows["A"]


@pytest.mark.parametrize(
    "methods, message",
    [
        ({"A": [_records({"Lift": _flags(3)})], "B": [_records({"Stack": _flags(3)})]}, "B was evaluated"),
        ({"A": [_records({"Lift": _flags(3)}), _records({"Stack": _flags(3)})]}, "A: its training seeds"),
        ({"A": [_records({"Lift": _flags(3)})]}, "reference 'B'"),
    ],
)
def test_methods_or_seeds_evaluated_on_other_episodes_are_refused(methods, message):
    with pytest.raises(ValueError, match=message):
        seed_episode_bootstrap(methods, reference="B" if message.startswith("reference") else "A")


def test_a_pair_differs_as_its_two_methods_against_the_reference_do_on_the_same_draws():
    """B − C from `pairs` is (B − A) − (C − A) point for point, and an interval of its own: B and C share
    their episodes, so B's 6 extra successes resolve against C as against A."""
    methods = {
        "A": [_records({"Lift": _flags(25)})],
        "B": [_records({"Lift": _flags(31)})],
        "C": [_records({"Lift": _flags(25)})],
    }
    result = seed_episode_bootstrap(methods, reference="A", pairs=[("B", "C"), ("B", "not run")])
    assert [(p["minuend"], p["subtrahend"]) for p in result["pairs"]] == [("B", "C")]
    pair = result["pairs"][0]["differences"][AVERAGE]
    assert pair["value"] == pytest.approx(6 / EPISODES)
    assert pair["CI95"] == result["differences"]["B"][AVERAGE]["CI95"]
