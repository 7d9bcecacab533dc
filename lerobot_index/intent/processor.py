"""`IntentProcessorStep`: the γ chunk target, computed from the batch's own action chunk.

LeRobot chunks only the `action` key, so γ targets are derived where the chunk exists: from
`action[..., 6:12]` (physical hand joint targets, before normalisation) with the hand model's FK and the
per-task bounds. The result goes to the transition's complementary data under `INDEX_GAMMA_TARGET`, which
LeRobot's `transition_to_batch` copies into the batch the policy sees. Without an action (inference) the
step passes the transition through untouched.

State: the hand id, the hand slice and the task names are the step's JSON config; the bounds are tensors in
its state file, so `save_pretrained` / `from_pretrained` restore exactly the calibration it trained with.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.processor import EnvTransition, ProcessorStep, ProcessorStepRegistry, TransitionKey

from lerobot_index.intent.bounds import IntentBounds, gamma_formula
from lerobot_index.intent.calibration import ALL_TASKS, IntentCalibration, bounds_key
from lerobot_index.intent.hand_models import get_hand_model

INDEX_GAMMA_TARGET = "index.gamma_target"
"""Batch key of the γ chunk target, shape = action.shape[:-1]."""


@ProcessorStepRegistry.register("index_intent_processor")
@dataclass
class IntentProcessorStep(ProcessorStep):
    """Adds the γ target chunk computed from `action[..., hand_slice]` to the batch."""

    hand: str = "fdh6"
    """Hand model id whose FK computes the aperture."""
    hand_slice: tuple[int, int] = (6, 12)
    """Where the 6 hand joint targets (rad) sit in the action."""
    aperture: str = "unsigned"
    """Aperture kind the bounds are in ("unsigned" = the paper's d_v, or "signed")."""
    tasks: list[str] = field(default_factory=list)
    """Task strings, in the order of the rows of the bounds state; "*" is the pooled fallback."""
    bounds: dict[str, IntentBounds] | None = None
    """Bounds per task at construction; afterwards they live in the d_min / d_max state tensors."""

    def __post_init__(self):
        self.hand_slice = tuple(self.hand_slice)
        self._hand = get_hand_model(self.hand)  # fails early, listing the known hands
        if self.bounds is not None:
            self.tasks = list(self.bounds)
            self._d_min = torch.tensor([self.bounds[t].d_min for t in self.tasks], dtype=torch.float64)
            self._d_max = torch.tensor([self.bounds[t].d_max for t in self.tasks], dtype=torch.float64)
            self.bounds = None
        else:  # filled by load_state_dict
            self._d_min = torch.full((len(self.tasks),), float("nan"), dtype=torch.float64)
            self._d_max = torch.full((len(self.tasks),), float("nan"), dtype=torch.float64)

    @classmethod
    def from_calibration(cls, calibration: IntentCalibration) -> IntentProcessorStep:
        return cls(
            hand=calibration.hand,
            hand_slice=calibration.hand_slice,
            aperture=calibration.aperture,
            bounds=dict(calibration.bounds),
        )

    def bounds_for(self, task: str) -> IntentBounds:
        i = self.tasks.index(bounds_key(task, self.tasks))
        return IntentBounds(float(self._d_min[i]), float(self._d_max[i]))

    def gamma(self, action: torch.Tensor, task: str | list[str] | tuple[str, ...] | None) -> torch.Tensor:
        """γ of every action in `action` (..., A); `task` is one string or one per leading batch element."""
        lo, hi = self.hand_slice
        if action.shape[-1] < hi:
            raise ValueError(
                f"action has {action.shape[-1]} dims; the hand slice {self.hand_slice} does not fit"
            )
        aperture = self._hand.aperture(action[..., lo:hi], self.aperture)
        tasks = [task] if task is None or isinstance(task, str) else list(task)
        if len(tasks) == 1:
            b = self.bounds_for(tasks[0] if tasks[0] is not None else ALL_TASKS)
            return b.gamma(aperture)
        if len(tasks) != action.shape[0]:
            raise ValueError(f"{len(tasks)} task strings for a batch of {action.shape[0]} actions")
        per = [self.bounds_for(t) for t in tasks]
        shape = (len(tasks),) + (1,) * (aperture.ndim - 1)
        d_min = torch.tensor([b.d_min for b in per], dtype=aperture.dtype, device=aperture.device).view(shape)
        d_max = torch.tensor([b.d_max for b in per], dtype=aperture.dtype, device=aperture.device).view(shape)
        return gamma_formula(aperture, d_min, d_max)

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        action = transition.get(TransitionKey.ACTION)
        if action is None:
            return transition
        new = dict(transition)
        comp = dict(new.get(TransitionKey.COMPLEMENTARY_DATA) or {})
        comp[INDEX_GAMMA_TARGET] = self.gamma(action, comp.get("task"))
        new[TransitionKey.COMPLEMENTARY_DATA] = comp
        return new

    def get_config(self) -> dict[str, Any]:
        return {
            "hand": self.hand,
            "hand_slice": list(self.hand_slice),
            "aperture": self.aperture,
            "tasks": list(self.tasks),
        }

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {"d_min": self._d_min.clone(), "d_max": self._d_max.clone()}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        d_min, d_max = state["d_min"].to(torch.float64), state["d_max"].to(torch.float64)
        if d_min.shape != (len(self.tasks),) or d_max.shape != (len(self.tasks),):
            raise ValueError(f"γ bounds state has {tuple(d_min.shape)} rows for {len(self.tasks)} tasks")
        for lo, hi in zip(d_min.tolist(), d_max.tolist(), strict=True):
            IntentBounds(lo, hi)  # validates: finite, d_max > d_min
        self._d_min, self._d_max = d_min, d_max

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features  # the γ target is a training label, not a policy feature
