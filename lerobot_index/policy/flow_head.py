"""Stage 1: flow matching over the chunk `[a_eef(6), s_γ]` (π0's convention), with the paper's loss.

Flow (π0 / openpi): x_t = t·ε + (1 − t)·x0 with ε ~ N(0, I), t ~ Beta(1.5, 1)·0.999 + 0.001; the expert
predicts the velocity v̂ ≈ ε − x0; sampling integrates Euler from t = 1 (noise) to t = 0 in
`num_flow_steps` steps (LeRobot's shared `euler_integrate`).

Loss ("index" head) on the clean estimate x̂0 = x_t − t·v̂, in the normalised action space:
    500·‖p* − p̂‖² + 10·‖r* − r̂‖² + 1·BCE_logit(ŝ_γ, γ̃*)       (λ's configurable)
The "native" head keeps π0's own objective, MSE(v̂, ε − x0) over all 12 dims.

How γ lives in x-space (identical in training and sampling):
    γ* ∈ [0, 1]   the γ processor's target (never a stored column)
    γ̃* = ε + (1 − 2ε)·γ*          label smoothing, ε = `gamma_label_smoothing` (0.05)
    s* = logit(γ̃*)                finite: |s*| ≤ logit(1 − ε) ≈ 2.94
    x0[..., 6] = s* / κ            κ = `gamma_logit_scale` (3), so the channel is unit-scale like the
                                   MIN_MAX-normalised EEF dims the noise is matched to
    ŝ_γ = κ·x̂0[..., 6]             the logit the BCE scores; BCE(ŝ, γ̃*) is minimal exactly at ŝ = s*,
                                   i.e. at x̂0 = x0, so the BCE and the flow agree on what x0 is
    γ̂ = clip((sigmoid(ŝ_γ) − ε) / (1 − 2ε), 0, 1)   undoes the smoothing: γ̂ is on γ's own scale
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from lerobot.policies.common.flow_matching import euler_integrate, sample_noise, sample_time_beta
from torch import Tensor

from lerobot_index.features import EEF_DIMS
from lerobot_index.policy.common import masked_mean, zero_padded

VelocityFn = Callable[[Tensor, Tensor], Tensor]
"""(x_t (B, H, A), time (B,)) -> v̂ (B, H, A)."""


class Stage1Flow:
    """The flow's maths for one variant; the velocity network is the backbone's expert (no weights here)."""

    def __init__(self, config):
        self.config = config
        self.dim = config.stage1_dim
        self.use_gamma = config.predicts_gamma
        self.objective = "velocity" if config.head == "native" else "clean"
        self.eps = config.gamma_label_smoothing
        self.kappa = config.gamma_logit_scale

    # --- the γ channel -------------------------------------------------------------------------------
    def smoothed_gamma(self, gamma: Tensor) -> Tensor:
        return self.eps + (1.0 - 2.0 * self.eps) * gamma

    def gamma_to_channel(self, gamma: Tensor) -> Tensor:
        return torch.logit(self.smoothed_gamma(gamma)) / self.kappa

    def channel_to_gamma(self, channel: Tensor) -> Tensor:
        return ((torch.sigmoid(self.kappa * channel) - self.eps) / (1.0 - 2.0 * self.eps)).clamp(0.0, 1.0)

    # --- targets, loss, sampling ---------------------------------------------------------------------
    def target(self, action: Tensor, gamma: Tensor | None) -> Tensor:
        """x0 (B, H, dim) from the normalised action chunk (B, H, 12) and the γ target (B, H)."""
        if self.objective == "velocity":
            return action
        x0 = action[..., :EEF_DIMS]
        if self.use_gamma:
            if gamma is None:
                raise KeyError(
                    "the Stage-1 γ channel needs `index.gamma_target` in the batch: build the preprocessor "
                    "with make_index_pre_post_processors (its γ step runs before the normaliser)"
                )
            x0 = torch.cat([x0, self.gamma_to_channel(gamma.to(x0.dtype))[..., None]], dim=-1)
        return x0

    def sample_time(self, batch_size: int, device) -> Tensor:
        c = self.config
        return sample_time_beta(
            batch_size,
            device,
            alpha=c.time_sampling_beta_alpha,
            beta=c.time_sampling_beta_beta,
            scale=c.time_sampling_scale,
            offset=c.time_sampling_offset,
        )

    def loss(
        self, velocity: VelocityFn, x0: Tensor, gamma: Tensor | None, valid: Tensor | None
    ) -> tuple[Tensor, dict[str, float]]:
        """Stage-1 loss of one random flow time per sample; padded chunk steps (valid False) excluded."""
        x0 = zero_padded(x0, valid)
        noise = sample_noise(x0.shape, x0.device).to(x0.dtype)
        time = self.sample_time(x0.shape[0], x0.device).to(x0.dtype)
        t = time[:, None, None]
        x_t = t * noise + (1.0 - t) * x0
        v_hat = velocity(x_t, time)
        if self.objective == "velocity":
            loss = masked_mean((v_hat - (noise - x0)) ** 2, valid)
            return loss, {"flow_mse": loss.item()}
        x0_hat = x_t - t * v_hat
        c = self.config
        pos = masked_mean(((x0_hat[..., :3] - x0[..., :3]) ** 2).sum(-1), valid)
        rot = masked_mean(((x0_hat[..., 3:6] - x0[..., 3:6]) ** 2).sum(-1), valid)
        loss = c.lambda_pos * pos + c.lambda_rot * rot
        logs = {"loss_pos": pos.item(), "loss_rot": rot.item()}
        if self.use_gamma:
            target = self.smoothed_gamma(gamma.to(x0.dtype))
            logit = self.kappa * x0_hat[..., EEF_DIMS]
            bce = F.binary_cross_entropy_with_logits(logit, target, reduction="none")
            intent = masked_mean(bce, valid)
            loss = loss + c.lambda_intent * intent
            logs["loss_intent"] = intent.item()
        return loss, logs

    def sample(self, velocity: VelocityFn, batch_size: int, device, dtype=torch.float32) -> Tensor:
        """x̂0 (B, H, dim) by Euler integration from noise; differentiable (Stage 2 trains through it)."""
        noise = sample_noise((batch_size, self.config.horizon, self.dim), device).to(dtype)
        return euler_integrate(velocity, noise, self.config.num_flow_steps)

    def split(self, x: Tensor) -> tuple[Tensor, Tensor | None]:
        """(â_eef (B, H, 6) normalised, γ̂ (B, H) in [0, 1] or None)."""
        gamma = self.channel_to_gamma(x[..., EEF_DIMS]) if self.use_gamma else None
        return x[..., :EEF_DIMS], gamma


def shift_gamma(gamma: Tensor, shift: int, history: Tensor | None = None) -> Tensor:
    """The timing intervention on a γ̂ chunk (B, H): out[:, j] = γ̂ at time j − shift.

    shift < 0 advances γ̂ (later predictions move earlier), shift > 0 delays it. `history` (B, T) holds the
    γ̂ predicted for the T steps already executed before this chunk (oldest first), so a delay reaches back
    into earlier chunks: out[:, j] = cat(history, γ̂)[:, T + j − shift]. Times before the first prediction
    and after the end of the chunk take the edge value (an advance past the horizon has nothing newer).
    """
    if shift == 0:
        return gamma
    past = history if history is not None else gamma[..., :0]
    extended = torch.cat([past, gamma], dim=-1)
    steps = torch.arange(gamma.shape[-1], device=gamma.device) + past.shape[-1] - shift
    return extended[..., steps.clamp(0, extended.shape[-1] - 1)]
