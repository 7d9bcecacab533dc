"""The backward-compatibility artefact: a small InDex, fixed inputs, and its outputs under fixed seeds.

`python -m tests.policy.artifact` (re)writes `tests/artifacts/policies/index_small/`; do it only for an
intended change of behaviour, and say so in the commit. The test loads the committed weights and checks the
committed outputs, so any unintended change to the model, the sampling or the loss shows up.
"""

from __future__ import annotations

from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from tests.policy.factories import observation, small_policy, training_batch

ARTIFACT = Path(__file__).resolve().parents[1] / "artifacts" / "policies" / "index_small"


def reference_inputs() -> tuple[dict, dict]:
    return observation(batch_size=2, seed=7), training_batch(batch_size=2, seed=7)


def reference_outputs(policy) -> dict[str, torch.Tensor]:
    obs, batch = reference_inputs()
    policy.eval()
    torch.manual_seed(1000)
    actions = policy.predict_action_chunk(obs)
    gamma = policy.last_gamma_chunk
    policy.train()
    torch.manual_seed(1000)
    loss, _ = policy.forward(batch)
    return {"actions": actions, "gamma": gamma, "loss": loss.detach()}


def write() -> None:
    policy = small_policy(seed=0, stage="joint")
    ARTIFACT.mkdir(parents=True, exist_ok=True)
    policy.save_pretrained(ARTIFACT)
    save_file(
        {k: v.contiguous() for k, v in reference_outputs(policy).items()}, ARTIFACT / "outputs.safetensors"
    )


def expected() -> dict[str, torch.Tensor]:
    return load_file(ARTIFACT / "outputs.safetensors")


if __name__ == "__main__":
    import lerobot_index  # noqa: F401

    write()
