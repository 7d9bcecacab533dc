"""The paper's claims in a comparison: each ordering is read off the paired bootstrap difference, unknown
methods or statistics are refused before anything runs, and claims never invalidate a results store."""

from __future__ import annotations

import json

import pytest

from lerobot_index.analysis.bootstrap import AVERAGE, seed_episode_bootstrap
from lerobot_index.analysis.compare import CompareConfig, Comparison
from lerobot_index.analysis.compare.claims import (
    HOLDS,
    NOT_RESOLVED,
    REVERSED,
    Claim,
    claims_markdown,
    evaluate_claims,
)
from lerobot_index.analysis.compare.config import resolve_config_path

EPISODES = 50


def _records(n_success: int) -> list[dict]:
    """Lift eval records: the first n_success episodes reach, grasp and succeed; the others reach only."""
    return [
        {
            "task": "Lift",
            "seed": 1000 + i,
            "funnel": {"reached": True, "grasped": i < n_success, "succeeded": i < n_success},
        }
        for i in range(EPISODES)
    ]


@pytest.fixture(scope="module")
def checked():
    methods = {name: [_records(n)] for name, n in {"full": 40, "native": 25, "twin": 40, "close": 38}.items()}
    claims = [
        Claim("full", "native"),  # 15 more successes on shared episodes: resolved
        Claim("native", "full"),  # the same, claimed the other way round
        Claim("full", "close"),  # 2 more: within the episodes' noise
        Claim("full", "twin", statistic="P(G|R)"),  # equal
        Claim("full", "not run yet"),
    ]
    bootstrap = seed_episode_bootstrap(methods, reference="full", pairs=[(c.better, c.worse) for c in claims])
    return evaluate_claims(claims, bootstrap["pairs"])


def test_each_claim_is_read_off_its_interval(checked):
    assert [c["verdict"] for c in checked] == [HOLDS, REVERSED, NOT_RESOLVED, NOT_RESOLVED, None]
    assert checked[0]["difference"]["value"] == pytest.approx(15 / EPISODES)
    assert checked[1]["difference"]["value"] == pytest.approx(-15 / EPISODES)


def test_the_table_shows_every_claim_and_marks_only_resolved_ones(checked):
    rows = [line for line in claims_markdown(checked).splitlines() if line.startswith("| ") and " > " in line]
    assert len(rows) == len(checked)
    assert "**holds**" in rows[0] and "+30.0" in rows[0]
    assert "**reversed**" in rows[1] and "not resolved" in rows[2] and "not evaluated yet" in rows[4]


def _state_config() -> dict:
    return json.loads(resolve_config_path("compare_state").read_text())


@pytest.mark.parametrize(
    "claim, message",
    [
        ({"better": "InDex", "worse": "Native"}, r"\['InDex'\] are no run's label"),
        ({"better": "Native", "worse": "ACT", "statistic": "SR_task Door"}, "statistic 'SR_task Door'"),
    ],
)
def test_a_claim_the_comparison_could_never_test_is_refused(claim, message):
    data = _state_config()
    data["claims"] = [claim]
    with pytest.raises(ValueError, match=message):
        CompareConfig.from_dict(data)


def test_the_state_config_checks_the_papers_orderings_on_every_method_it_compares():
    config = CompareConfig.load("compare_state")
    compared = {c.better for c in config.claims} | {c.worse for c in config.claims}
    assert compared == {run.label for run in config.runs.values()} - {"InDex (tiny), DDPM-100"}
    assert {c.statistic for c in config.claims} >= {AVERAGE, "P(G|R)", "P(T|G)"}


def test_claims_are_not_part_of_the_configuration_a_results_store_checks(tmp_path):
    data = _state_config()
    without = Comparison(CompareConfig.from_dict({**data, "claims": []}), tmp_path)
    changed = Comparison(CompareConfig.from_dict({**data, "claims": data["claims"][:1]}), tmp_path)
    assert without.config_text == changed.config_text
    other_runs = Comparison(CompareConfig.from_dict({**data, "eval_episodes": 49}), tmp_path)
    assert other_runs.config_text != without.config_text
    assert "claims" not in without.config_text and "85.8 vs 50.3" not in without.config_text
