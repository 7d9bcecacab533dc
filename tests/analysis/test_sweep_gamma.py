"""The γ̂ timing sweep: identical initial conditions for every offset; offset 0 is an unshifted eval."""

from __future__ import annotations

import json

import pytest

from lerobot_index.analysis.evaluate import EvalSettings, evaluate_policy
from lerobot_index.analysis.sweep_gamma import offset_dir, sweep_gamma

EPISODES, LENGTH = 2, 12


@pytest.fixture(scope="module")
def sweep(index_checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    results = sweep_gamma(index_checkpoint, out, ["Lift"], EPISODES, offsets=(0, 6), episode_length=LENGTH)
    episodes = {k: json.loads((offset_dir(out, k) / "episodes.json").read_text()) for k in (0, 6)}
    return out, results, episodes


def _initial_conditions(episodes):
    return [(e["seed"], e["initial"]) for e in episodes]


@pytest.mark.slow
def test_every_offset_runs_the_same_seeds_and_initial_states(sweep):
    _, results, episodes = sweep
    assert results["seeds"] == {"Lift": [1000, 1001]}
    assert _initial_conditions(episodes[0]) == _initial_conditions(episodes[6])


@pytest.mark.slow
def test_the_shift_reaches_the_policy(sweep):
    _, _, episodes = sweep
    assert episodes[0][0]["gamma_chunks"][0] != episodes[6][0]["gamma_chunks"][0]


@pytest.mark.slow
def test_offset_zero_equals_an_unshifted_evaluation(sweep, index_checkpoint, tmp_path):
    _, _, episodes = sweep
    evaluate_policy(
        EvalSettings(
            index_checkpoint, tmp_path, ["Lift"], n_episodes=EPISODES, episode_length=LENGTH, max_videos=0
        )
    )
    plain = json.loads((tmp_path / "episodes.json").read_text())
    assert [e["steps"] for e in plain] == [e["steps"] for e in episodes[0]]
    assert [e["gamma_chunks"] for e in plain] == [e["gamma_chunks"] for e in episodes[0]]


@pytest.mark.slow
def test_sweep_plot_is_written_and_decodable(sweep):
    import matplotlib.image

    out, _, _ = sweep
    image = matplotlib.image.imread(out / "sweep.png")
    assert image.shape[0] > 200 and image.shape[1] > 400 and image[..., :3].std() > 0.05
