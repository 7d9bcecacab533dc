import json

import numpy as np
import pytest
import torch
from lerobot.processor import PolicyProcessorPipeline
from lerobot.processor.converters import batch_to_transition, transition_to_batch

from lerobot_index.intent import IntentBounds, IntentCalibration, get_hand_model
from lerobot_index.intent.processor import INDEX_GAMMA_TARGET, IntentProcessorStep

BOUNDS = {"lift the cube": IntentBounds(0.02, 0.18), "stack the cubes": IntentBounds(0.03, 0.15)}


def _batch(tasks, horizon=8, seed=0):
    hand = get_hand_model("fdh6")
    rng = np.random.default_rng(seed)
    action = np.zeros((len(tasks), horizon, 12))
    action[..., :6] = rng.normal(0, 0.01, (len(tasks), horizon, 6))
    action[..., 6:] = hand.normalized_to_joints(rng.uniform(-1, 1, (len(tasks), horizon, 6)))
    return {"action": torch.tensor(action, dtype=torch.float32), "task": list(tasks)}


def _pipeline(step):
    return PolicyProcessorPipeline(
        steps=[step],
        name="policy_preprocessor",
        to_transition=batch_to_transition,
        to_output=transition_to_batch,
    )


def test_gamma_target_equals_independent_fk_with_each_samples_task_bounds():
    batch = _batch(["lift the cube", "stack the cubes", "lift the cube"])
    out = _pipeline(IntentProcessorStep(hand="fdh6", bounds=BOUNDS))(batch)
    hand = get_hand_model("fdh6")
    d = hand.aperture(batch["action"][..., 6:12].double().numpy())
    expected = np.stack([BOUNDS[t].gamma(d[i]) for i, t in enumerate(batch["task"])])
    assert out[INDEX_GAMMA_TARGET].shape == (3, 8)
    np.testing.assert_allclose(out[INDEX_GAMMA_TARGET].numpy(), expected, atol=1e-5)


def test_action_chunk_is_left_untouched():
    batch = _batch(["lift the cube"] * 2)
    out = _pipeline(IntentProcessorStep(hand="fdh6", bounds=BOUNDS))(dict(batch))
    torch.testing.assert_close(out["action"], batch["action"])


def test_step_without_action_passes_the_observation_through():
    step = IntentProcessorStep(hand="fdh6", bounds=BOUNDS)
    out = _pipeline(step)({"observation.state": torch.zeros(1, 12), "task": ["lift the cube"]})
    assert INDEX_GAMMA_TARGET not in out
    assert torch.equal(out["observation.state"], torch.zeros(1, 12))


def test_unknown_task_uses_pooled_bounds_when_calibrated_and_fails_otherwise():
    pooled = IntentProcessorStep(hand="fdh6", bounds={**BOUNDS, "*": IntentBounds(0.01, 0.2)})
    assert pooled.bounds_for("open the drawer") == IntentBounds(0.01, 0.2)
    strict = IntentProcessorStep(hand="fdh6", bounds=BOUNDS)
    with pytest.raises(KeyError, match="open the drawer"):
        _pipeline(strict)(_batch(["open the drawer"]))


def test_processor_round_trips_through_save_and_from_pretrained_with_its_bounds(tmp_path):
    cal = IntentCalibration("fdh6", "gr1_fdh6", dict(BOUNDS), "test")
    pipe = _pipeline(IntentProcessorStep.from_calibration(cal))
    pipe.save_pretrained(tmp_path)
    config = json.loads((tmp_path / "policy_preprocessor.json").read_text())
    entry = config["steps"][0]
    assert entry["registry_name"] == "index_intent_processor"
    assert "0.18" not in json.dumps(entry["config"])  # the bounds live in the state file, not the JSON
    assert (tmp_path / entry["state_file"]).is_file()

    loaded = PolicyProcessorPipeline.from_pretrained(
        tmp_path,
        config_filename="policy_preprocessor.json",
        to_transition=batch_to_transition,
        to_output=transition_to_batch,
    )
    assert loaded.steps[0].bounds_for("stack the cubes") == BOUNDS["stack the cubes"]
    batch = _batch(["stack the cubes", "lift the cube"], seed=3)
    torch.testing.assert_close(loaded(dict(batch))[INDEX_GAMMA_TARGET], pipe(dict(batch))[INDEX_GAMMA_TARGET])


def test_saved_degenerate_bounds_are_rejected_on_load():
    step = IntentProcessorStep(hand="fdh6", tasks=["lift the cube"])
    with pytest.raises(ValueError, match="degenerate"):
        step.load_state_dict({"d_min": torch.tensor([0.1]), "d_max": torch.tensor([0.05])})


def test_hand_slice_outside_the_action_is_an_error():
    step = IntentProcessorStep(hand="fdh6", hand_slice=(12, 18), bounds=BOUNDS)
    with pytest.raises(ValueError, match="hand slice"):
        step.gamma(torch.zeros(2, 8, 12), "lift the cube")


def test_processor_computes_gamma_in_its_calibrations_aperture_kind():
    step = IntentProcessorStep(hand="fdh6", aperture="signed", bounds={"*": IntentBounds(-0.06, 0.05)})
    batch = _batch(["lift the cube"], seed=4)
    d = get_hand_model("fdh6").aperture(batch["action"][..., 6:12].double().numpy(), "signed")
    np.testing.assert_allclose(
        step.gamma(batch["action"], "lift the cube").numpy(), np.clip((0.05 - d) / 0.11, 0, 1), atol=1e-5
    )
    assert step.get_config()["aperture"] == "signed"
