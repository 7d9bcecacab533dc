"""`IndexPolicy`: the LeRobot face of InDex (found by LeRobot from `IndexConfig`'s module name).

Thin by design: the model is `lerobot_index.policy.model.IndexModel`. This class adds what LeRobot's
loops need — the action queue, per-stage param groups, and the training-step buffer that drives the
backbone freeze (lerobot-train calls `update()` after every optimizer step without a step number; the
buffer is saved in `model.safetensors`, so `--resume` continues the schedule). Starting a different stage
from a checkpoint (Stage 2 from Stage 1) restarts the count.

The freeze stops gradients in the forward pass instead of switching `requires_grad` off: LeRobot's DDP /
FSDP wrapper and its weight EMA take the trainable parameters once, when training starts, so a backbone
that thawed later would be neither synchronised across processes nor averaged.
"""

from __future__ import annotations

import contextlib
import logging
from collections import deque
from pathlib import Path

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from safetensors.torch import load_file
from torch import Tensor

from lerobot_index.configuration_index import IndexConfig
from lerobot_index.errors import UserError
from lerobot_index.policy.model import IndexModel

logger = logging.getLogger(__name__)
STAGE_CODES = {"1": 1, "2": 2, "joint": 3}
GAMMA_HISTORY = 64
"""Executed steps of γ̂ kept for delayed timing interventions (the paper sweeps up to 12)."""


class IndexPolicy(PreTrainedPolicy):
    config_class = IndexConfig
    name = "index"

    def __init__(self, config: IndexConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.model = IndexModel(config)
        # Optimizer steps taken in the current stage, and the stage they count: a checkpoint of another
        # stage (Stage 2 started from Stage 1) restarts the count.
        self.register_buffer("train_step", torch.zeros((), dtype=torch.long))
        self.register_buffer("train_stage", torch.tensor(STAGE_CODES[config.stage], dtype=torch.long))
        self.register_load_state_dict_post_hook(lambda module, incompatible: module._restart_other_stage())
        # (B, horizon) γ̂ of the latest chunk (after gamma_shift), a new tensor per query: the analyses
        # (lerobot_index.analysis.evaluate) record it whenever the object changes.
        self.last_gamma_chunk: Tensor | None = None
        # (B, T) unshifted γ̂ predicted for the steps executed so far (latest GAMMA_HISTORY): the past a
        # `gamma_shift` delay longer than what the current chunk holds reads from.
        self._gamma_history: Tensor | None = None
        self._raw_gamma: Tensor | None = None
        self._action_queue: deque[Tensor] = deque(maxlen=config.n_action_steps)
        if config.stage1_checkpoint and config.stage == "2" and not config.pretrained_path:
            self._load_stage1(Path(config.stage1_checkpoint))
        elif config.stage == "2" and not config.pretrained_path:
            logger.warning("InDex stage 2 without a Stage-1 checkpoint: the Stage-1 modules start untrained")
        if not config.use_peft:  # PEFT owns requires_grad; own LoRA adapters froze the VLM with the rest
            for p in self.model.encoder_parameters():
                p.requires_grad_(True)

    def _load_stage1(self, path: Path) -> None:
        """The checkpoint's weights, except tensors whose shape this variant changes: the Stage-1 run's
        (untrained) hand decoder differs from a "vision_only" decoder, which has no Stage-1 chunk input,
        so those keep their fresh initialisation (the decoder ablations share one Stage 1)."""
        file = path / "model.safetensors" if path.is_dir() else path
        own = self.state_dict()
        weights = load_file(str(file))
        reshaped = [k for k, v in weights.items() if k in own and own[k].shape != v.shape]
        for key in reshaped:
            del weights[key]
        missing, unexpected = self.load_state_dict(weights, strict=False)
        logger.info(
            "Stage 2 from %s (missing %d, unexpected %d, reshaped (fresh) %d keys)",
            file,
            len(missing),
            len(unexpected),
            len(reshaped),
        )

    # --- the step buffer and the freeze -------------------------------------------------------------
    def _restart_other_stage(self) -> None:
        stage = STAGE_CODES[self.config.stage]
        if int(self.train_stage) != stage:  # a checkpoint of another stage starts this one afresh
            self.train_step.zero_()
            self.train_stage.fill_(stage)

    @property
    def backbone_frozen(self) -> bool:
        c = self.config
        return c.stage == "1" and int(self.train_step) < c.freeze_backbone_steps and not c.use_peft

    @contextlib.contextmanager
    def _frozen_encoder(self):
        """While the backbone is frozen, the forward pass records no gradient path to the encoder's
        weights (they get no `.grad`, so AdamW leaves them untouched); `requires_grad` is back on as soon
        as the pass is recorded."""
        if not (self.backbone_frozen and torch.is_grad_enabled()):
            yield
            return
        encoder = [p for p in self.model.encoder_parameters() if p.requires_grad]
        for p in encoder:
            p.requires_grad_(False)
        try:
            yield
        finally:
            for p in encoder:
                p.requires_grad_(True)

    def trained_parameters(self) -> list[torch.nn.Parameter]:
        """The parameters the next update trains: those with `requires_grad`, less a frozen encoder."""
        frozen = {id(p) for p in self.model.encoder_parameters()} if self.backbone_frozen else set()
        return [p for p in self.parameters() if p.requires_grad and id(p) not in frozen]

    def update(self) -> None:
        """Called by lerobot-train after each optimizer step."""
        self.train_step += 1

    def get_optim_params(self) -> list[dict]:
        """Param groups with their stage's LRs, the stage's main group first (lerobot-train logs the LR of
        group 0). A frozen backbone is in the optimizer from the start (AdamW skips parameters without
        gradients) and trains once it thaws."""
        c = self.config
        if c.stage == "1":
            lrs = {"stage1_head": c.lr, "backbone": c.backbone_lr, "hand_decoder": c.decoder_lr}
        elif c.stage == "2":
            lrs = {"hand_decoder": c.decoder_lr, "stage1_head": c.upstream_lr, "backbone": c.upstream_lr}
        else:
            lrs = dict.fromkeys(("stage1_head", "backbone", "hand_decoder"), c.lr)
        params = {
            "stage1_head": self.model.stage1_parameters(),
            "backbone": self.model.encoder_parameters(),
            "hand_decoder": self.model.decoder_parameters(),
        }
        return [{"name": k, "params": params[k], "lr": lr} for k, lr in lrs.items() if params[k]]

    # --- LeRobot's PEFT path (`lerobot-train --policy.path=<InDex checkpoint> --peft.r=…`) ------------
    def _get_default_peft_targets(self) -> dict:
        """LoRA on the VLA's action expert (the same layers as `lora_rank`), new heads trained in full."""
        from lerobot_index.configuration_index import VLA_BACKBONES

        if self.config.backbone not in VLA_BACKBONES:
            return {"target_modules": "all-linear", "modules_to_save": []}
        inner = self.config.lora_target_modules or type(self.model.backbone).default_lora_targets
        new_heads = ("decoder", "projection")
        heads = [f"model.{name}" for name in new_heads if getattr(self.model, name) is not None]
        return {"target_modules": rf"model\.backbone\.vla\.(?:{inner})", "modules_to_save": heads}

    def _validate_peft_config(self, peft_config) -> None:
        if self.config.lora_rank:
            raise ValueError(
                f"this InDex policy carries its own LoRA adapters (lora_rank={self.config.lora_rank}); drop "
                " the --peft.* flags or train from a policy without them"
            )
        if not self.config.pretrained_path:
            raise ValueError(
                "LeRobot's --peft.* path adapts a trained policy: pass --policy.path=<an InDex checkpoint>. "
                "To train InDex from a pretrained VLA with LoRA, use --policy.backbone=pi05 "
                "--policy.pretrained_backbone_path=lerobot/pi05_base --policy.lora_rank=16 (see "
                "policies_configs/index_pi05_stage1.json)"
            )

    # --- LeRobot's policy API -------------------------------------------------------------------------
    def reset(self) -> None:
        self._action_queue.clear()
        self.last_gamma_chunk = None
        self._gamma_history = None

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        with self._frozen_encoder():
            loss, logs = self.model.compute_loss(batch)
        logs["train_step"] = float(self.train_step)
        logs["backbone_frozen"] = float(self.backbone_frozen)
        return loss, logs

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        self._check_cameras(batch)
        actions, gamma, self._raw_gamma = self.model.predict_chunk(batch, self._gamma_history)
        self.last_gamma_chunk = gamma
        return actions

    def _check_cameras(self, batch: dict[str, Tensor]) -> None:
        """An env rendering another image size than the policy was trained on (`lerobot-eval
        --env.image_size`) is refused: the backbone would otherwise resize and run on frames it never saw."""
        for key in self.config.image_features:
            if key in batch and tuple(batch[key].shape[-3:]) != tuple(self.config.input_features[key].shape):
                raise UserError(
                    f"{key} is {tuple(batch[key].shape[-3:])}; the policy was trained on "
                    f"{tuple(self.config.input_features[key].shape)}",
                    "the env's cameras",
                    f"evaluate with --env.image_size={self.config.input_features[key].shape[-1]}",
                )

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        if not self._action_queue:
            n = self.config.n_action_steps
            chunk = self.predict_action_chunk(batch)[:, :n]
            self._action_queue.extend(chunk.transpose(0, 1))
            if self._raw_gamma is not None:  # what the executed steps' γ̂ was, before any shift
                past = [] if self._gamma_history is None else [self._gamma_history]
                self._gamma_history = torch.cat([*past, self._raw_gamma[:, :n]], dim=-1)[:, -GAMMA_HISTORY:]
        return self._action_queue.popleft()
