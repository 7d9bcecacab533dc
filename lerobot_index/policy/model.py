"""`IndexModel`: backbone, Stage-1 flow, Stage-2 decoder (or a baseline head), wired per variant.

One architecture for every training stage: a Stage-1 checkpoint already holds the (untrained) decoder, so
Stage 2 loads it whole and only the losses and learning rates change. The Stage-2 condition is built from
the Stage-1 chunks *sampled* exactly as at deployment (Euler from noise, `num_flow_steps`), with gradients
flowing back into the expert and the backbone; the batch's EEF and γ targets never reach the decoder.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from lerobot_index.features import EEF_DIMS, HAND_DIMS, HAND_HISTORY_KEY
from lerobot_index.intent.processor import INDEX_GAMMA_TARGET
from lerobot_index.policy.backbones import BackboneContext, make_backbone
from lerobot_index.policy.common import masked_mean, mlp, parameters_of
from lerobot_index.policy.flow_head import Stage1Flow, shift_gamma
from lerobot_index.policy.hand_decoder import DecoderCondition, make_hand_decoder

ACTION_DIMS = EEF_DIMS + HAND_DIMS


class IndexModel(nn.Module):
    def __init__(self, config):
        super().__init__()
        self.config = config
        projection = config.head == "direct_projection"
        self.flow = None if projection else Stage1Flow(config)
        self.backbone = make_backbone(config, expert_dim=0 if projection else config.stage1_dim)
        hist = config.input_features.get(HAND_HISTORY_KEY)
        self.uses_history = hist is not None
        self.projection = (
            mlp([self.backbone.dim, *config.projection_dims, config.horizon * ACTION_DIMS])
            if projection
            else None
        )
        self.decoder = None
        if config.head == "index":
            local_dim = 0 if config.vision_only else EEF_DIMS + int(config.use_gamma)
            global_dim = self.backbone.dim + (hist.shape[0] if hist is not None else 0)
            self.decoder = make_hand_decoder(config, global_dim, local_dim)

    # --- parameter groups (the policy turns them into optimizer groups) -----------------------------
    def encoder_parameters(self) -> list[nn.Parameter]:
        return self.backbone.encoder_parameters()

    def stage1_parameters(self) -> list[nn.Parameter]:
        return self.backbone.expert_parameters() + parameters_of(self.projection)

    def decoder_parameters(self) -> list[nn.Parameter]:
        return parameters_of(self.decoder)

    # --- pieces ---------------------------------------------------------------------------------------
    def _velocity(self, context: BackboneContext):
        return lambda x_t, time: self.backbone.velocity(context, x_t, time)

    def stage1_sample(self, context: BackboneContext) -> tuple[Tensor, Tensor | None]:
        """(â_eef, γ̂) sampled from the flow as at deployment (differentiable)."""
        x = self.flow.sample(self._velocity(context), context.z.shape[0], context.z.device, context.z.dtype)
        return self.flow.split(x)

    def condition(
        self, context: BackboneContext, batch: dict, eef: Tensor | None, gamma: Tensor | None
    ) -> DecoderCondition:
        """c = [z_VLA, q_hist] globally and [â_eef, γ̂] per chunk step (only what the variant keeps)."""
        parts = [context.z]
        if self.uses_history:
            parts.append(batch[HAND_HISTORY_KEY].to(context.z.dtype))
        local = None
        if not self.config.vision_only:
            use_gamma = gamma is not None and self.config.use_gamma
            local = torch.cat([eef, gamma[..., None]], -1) if use_gamma else eef
        return DecoderCondition(torch.cat(parts, dim=-1), local)

    # --- training -------------------------------------------------------------------------------------
    def compute_loss(self, batch: dict) -> tuple[Tensor, dict[str, float]]:
        c = self.config
        action = batch["action"]
        pad = batch.get("action_is_pad")
        valid = None if pad is None else ~pad
        context = self.backbone.encode(batch)
        if self.projection is not None:
            pred = self.projection(context.z).view(action.shape[0], c.horizon, ACTION_DIMS)
            loss = masked_mean(F.mse_loss(pred, action, reduction="none"), valid)
            return loss, {"loss_mse": loss.item()}

        loss = action.new_zeros(())
        logs: dict[str, float] = {}
        if c.stage in ("1", "joint"):
            gamma = batch.get(INDEX_GAMMA_TARGET)
            x0 = self.flow.target(action, gamma)
            stage1, logs = self.flow.loss(self._velocity(context), x0, gamma, valid)
            loss = loss + stage1
            logs["loss_stage1"] = stage1.item()
        if self.decoder is not None and c.stage in ("2", "joint"):
            eef, gamma_hat = None, None
            if not c.vision_only:
                with torch.set_grad_enabled(torch.is_grad_enabled() and c.stage1_in_graph):
                    eef, gamma_hat = self.stage1_sample(context)
            cond = self.condition(context, batch, eef, gamma_hat)
            hand, hand_logs = self.decoder.loss(action[..., EEF_DIMS:], cond, valid)
            loss = loss + c.lambda_hand * hand
            logs.update(hand_logs)
        return loss, logs

    # --- inference ------------------------------------------------------------------------------------
    @torch.no_grad()
    def predict_chunk(
        self, batch: dict, gamma_history: Tensor | None = None
    ) -> tuple[Tensor, Tensor | None, Tensor | None]:
        """Normalised action chunk (B, H, 12), the γ̂ chunk (B, H) the decoder saw and the unshifted γ̂
        chunk (None without γ). `gamma_history`: γ̂ predicted for the executed steps before this chunk,
        which a `gamma_shift` delay reads from (see `shift_gamma`)."""
        c = self.config
        context = self.backbone.encode(batch)
        bsz = context.z.shape[0]
        if self.projection is not None:
            return self.projection(context.z).view(bsz, c.horizon, ACTION_DIMS), None, None
        if self.decoder is None:  # native: the flow is the whole 12-D action
            x = self.flow.sample(self._velocity(context), bsz, context.z.device, context.z.dtype)
            return x, None, None
        eef, raw = self.stage1_sample(context)
        gamma = None if raw is None else shift_gamma(raw, c.gamma_shift, gamma_history)  # â_eef unchanged
        cond = self.condition(context, batch, None if c.vision_only else eef, gamma)
        hand = self.decoder.sample(cond)
        return torch.cat([eef, hand], dim=-1), gamma, raw
