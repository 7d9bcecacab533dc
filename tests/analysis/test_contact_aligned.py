"""Contact alignment puts t = 0 at each rollout's first contact step (synthetic rollouts)."""

from __future__ import annotations

import json

import numpy as np

from lerobot_index.analysis.contact_aligned import align, executed_gamma, smooth, summarize
from lerobot_index.cli import main

WINDOW = 10


def _rollout(first_contact: int, n: int = 40) -> dict:
    """Contacts from `first_contact` on, the hand closing linearly, one γ̂ chunk of 8 every 6 steps."""
    steps = [{"contacts": int(t >= first_contact) * 2, "hand_q": [0.1 * t] * 5 + [0.0]} for t in range(n)]
    chunks = [{"step": q, "gamma_hat": [q / 100 + k / 1000 for k in range(8)]} for q in range(0, n, 6)]
    return {"steps": steps, "gamma_chunks": chunks, "task": "Lift", "seed": first_contact}


def test_first_contact_is_at_t0_for_every_rollout():
    for first in (12, 25):
        aligned = align(_rollout(first), WINDOW)
        contacts = aligned["contacts"]
        assert aligned["first_contact_step"] == first
        assert contacts[WINDOW] > 0 and np.all(contacts[:WINDOW] == 0)


def test_rollout_without_contact_is_left_out_and_counted():
    no_contact = _rollout(first_contact=1000)
    summary = summarize([_rollout(12), no_contact], WINDOW)
    assert summary["rollouts"] == 1 and summary["without_contact"] == 1


def test_executed_gamma_reads_the_latest_chunk_at_each_step():
    gamma = executed_gamma(_rollout(12)["gamma_chunks"], 40)
    assert gamma[0] == 0.0 and gamma[5] == 0.005  # entry 5 of the chunk predicted at step 0
    assert gamma[6] == 0.06  # a new query at step 6 restarts at entry 0


def test_smoothing_keeps_a_constant_and_ignores_missing_samples():
    x = np.array([np.nan, np.nan, 3.0, 3.0, 3.0, 3.0, np.nan])
    out = smooth(x)
    np.testing.assert_allclose(out[2:6], 3.0)
    assert np.isnan(out[0]) and np.isnan(out[-1])


def test_contact_aligned_cli_overlays_two_policies_in_a_decodable_plot(tmp_path):
    import matplotlib.image

    for name, firsts in (("full", (12, 20)), ("no_gamma", (15,))):
        (tmp_path / name).mkdir()
        (tmp_path / name / "episodes.json").write_text(json.dumps([_rollout(f) for f in firsts]))
    out = tmp_path / "plot"
    args = ["contact-aligned", f"Full={tmp_path / 'full'}", f"w/o γ={tmp_path / 'no_gamma'}"]
    assert main([*args, "--output-dir", str(out), "--window", str(WINDOW)]) == 0
    image = matplotlib.image.imread(out / "contact_aligned.png")
    assert image.shape[0] > 500 and image.shape[1] > 500 and image[..., :3].std() > 0.05
    saved = json.loads((out / "contact_aligned.json").read_text())
    assert saved["Full"]["rollouts"] == 2 and saved["w/o γ"]["rollouts"] == 1
