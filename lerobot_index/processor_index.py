"""`make_index_pre_post_processors`: LeRobot's default policy steps plus the γ target step.

Preprocessor: rename -> batch dim -> device -> γ target (`index_intent_processor`) -> normalise -> (VLA
backbones) prompt and tokenizer. The γ step
must see the physical hand joint targets (rad), so it runs before the normaliser; it only acts on batches
with an `action` (training), so inference passes straight through. Built from
`make_default_policy_processor_steps`, the pipelines hold the steps lerobot-train / lerobot-eval override
by name (device_processor, normalizer_processor, unnormalizer_processor, rename_observations_processor).

Where the γ calibration comes from: the dataset's, stored with its `index.gamma` column (written by the
converter or `lerobot-index annotate`; a γ column without one is an error). A dataset without γ (a hand
dataset never annotated) gets the hand's own references — open pre-shape (γ = 0) and the half-closure pose
where thumb and fingertips meet (γ = 1) — with a warning. The bounds are saved in the step's state, so a
checkpoint carries the calibration it trained with.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines

from lerobot_index.errors import require
from lerobot_index.intent import ALL_TASKS, GAMMA_KEY, IntentBounds, IntentCalibration, get_hand_model
from lerobot_index.intent.processor import IntentProcessorStep
from lerobot_index.lerobot_api import runtime_dataset_meta
from lerobot_index.policy.backbones.base import backbone_class

logger = logging.getLogger(__name__)


def reference_calibration(hand: str) -> IntentCalibration:
    """Bounds from the hand's references, for every task: all fingers open vs half closure (normalised
    joint 0, where the aperture is smallest), thumb yaw opposed in both."""
    model = get_hand_model(hand)
    open_q = model.normalized_to_joints(np.array([-1.0] * 5 + [1.0]))
    grasp_q = model.normalized_to_joints(np.array([0.0] * 5 + [1.0]))
    bounds = IntentBounds.from_references(model, open_q, grasp_q)
    method = "hand references: open pre-shape (normalised -1) and half closure (normalised 0)"
    return IntentCalibration(hand, hand, {ALL_TASKS: bounds}, method)


def intent_calibration(config, dataset_meta: Any | None) -> IntentCalibration:
    """The training dataset's γ calibration; the hand's references (with a warning) for a dataset without
    an `index.gamma` column, or when no dataset is given."""
    if dataset_meta is not None:
        where = str(getattr(dataset_meta, "root", None) or getattr(dataset_meta, "repo_id", "the dataset"))
        calibration = IntentCalibration.from_features(dataset_meta.features, where)
        if calibration is not None:
            require(
                calibration.hand == config.hand,
                f"the dataset's γ is calibrated for the {calibration.hand} hand, the policy is configured "
                f"for the {config.hand} hand",
                f"{where}, --policy.hand",
                f"train with --policy.hand={calibration.hand}",
            )
            return calibration
    logger.warning(
        "the dataset (%s) has no '%s' column: γ targets use the %s hand's reference bounds; run "
        "`lerobot-index annotate` for task-calibrated bounds",
        getattr(dataset_meta, "root", None),
        GAMMA_KEY,
        config.hand,
    )
    return reference_calibration(config.hand)


def make_index_pre_post_processors(config, dataset_stats=None, dataset_meta=None):
    """(preprocessor, postprocessor) for `IndexConfig`; LeRobot passes `dataset_meta` when it has one."""
    # lerobot-train passes dataset_meta only to reward models; make_policy leaves it on the config.
    dataset_meta = dataset_meta or runtime_dataset_meta(config)
    s = make_default_policy_processor_steps(config, dataset_stats)
    steps = [s.rename_observations, s.add_batch_dim, s.to_device]
    if config.predicts_gamma:
        steps.append(IntentProcessorStep.from_calibration(intent_calibration(config, dataset_meta)))
    steps.append(s.normalize)
    # After the normaliser: π0.5 writes the normalised state into its prompt.
    steps += backbone_class(config.backbone).language_steps(config)
    return make_policy_processor_pipelines(input_steps=steps, output_steps=[s.unnormalize, s.to_cpu])
