"""Stage 2: hand decoders mapping the condition c = [z_VLA, q_hist, â_eef, γ̂] to the 8×6 hand chunk.

The condition has two parts (`DecoderCondition`):
- global: [z_VLA, q_hist], one vector per sample (FiLM in the U-Net);
- local: the predicted Stage-1 chunks [â_eef(6), γ̂(1)] per chunk step (B, H, 7), aligned with the hand
  chunk step by step. The U-Net gets them as extra input channels beside the noisy hand chunk, so step j
  of the hand trajectory is denoised next to â_eef[j] and γ̂[j]; its output has the 6 hand channels only.
Variants drop parts: w/o γ has 6 local channels, vision-only none.

`DiffusionHandDecoder` reuses LeRobot's `DiffusionConditionalUnet1d` and diffusers' DDPM/DDIM schedulers
(ε- or sample-prediction, 100 train steps); `MlpHandDecoder` is the paper's 256-512-1024-512-256 MLP ablation.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.diffusion.modeling_diffusion import DiffusionConditionalUnet1d
from torch import Tensor, nn

from lerobot_index.features import HAND_DIMS
from lerobot_index.lerobot_api import make_noise_scheduler
from lerobot_index.policy.common import masked_mean, mlp, zero_padded


@dataclass
class DecoderCondition:
    global_cond: Tensor
    """(B, G): [z_VLA, q_hist]."""
    local_cond: Tensor | None
    """(B, H, L): the predicted Stage-1 chunks per step, or None (vision-only)."""

    def flat(self) -> Tensor:
        if self.local_cond is None:
            return self.global_cond
        return torch.cat([self.global_cond, self.local_cond.flatten(1)], dim=1)


class DiffusionHandDecoder(nn.Module):
    """DDPM over the hand chunk with a 1-D conditional U-Net, predicting ε or the clean chunk."""

    def __init__(self, config, global_dim: int, local_dim: int):
        super().__init__()
        self.config = config
        self.local_dim = local_dim
        unet_config = DiffusionConfig(
            device="cpu",
            horizon=config.horizon,
            n_obs_steps=1,
            n_action_steps=config.n_action_steps,
            down_dims=tuple(config.decoder_down_dims),
            kernel_size=config.decoder_kernel_size,
            n_groups=config.decoder_n_groups,
            diffusion_step_embed_dim=config.decoder_step_embed_dim,
            use_film_scale_modulation=config.decoder_film_scale,
            pretrained_backbone_weights=None,
            push_to_hub=False,
        )
        # The U-Net maps D input channels to D outputs; ours are [noisy hand, local condition] -> ε_hand.
        unet_config.output_features = {
            "action": PolicyFeature(type=FeatureType.ACTION, shape=(HAND_DIMS + local_dim,))
        }
        self.unet = DiffusionConditionalUnet1d(unet_config, global_cond_dim=global_dim)
        self.unet.final_conv[-1] = nn.Conv1d(config.decoder_down_dims[0], HAND_DIMS, 1)
        self.train_scheduler = self._scheduler("DDPM")
        self._samplers: dict[tuple[str, int], object] = {}

    def _scheduler(self, kind: str):
        c = self.config
        return make_noise_scheduler(
            kind,
            num_train_timesteps=c.num_train_timesteps,
            beta_start=c.beta_start,
            beta_end=c.beta_end,
            beta_schedule=c.beta_schedule,
            clip_sample=c.clip_sample,
            clip_sample_range=c.clip_sample_range,
            prediction_type=c.decoder_prediction_type,
        )

    def sampler(self):
        """The inference scheduler of the current config (rebuilt if `noise_scheduler` / steps change)."""
        c = self.config
        key = (c.noise_scheduler, c.num_inference_steps or c.num_train_timesteps)
        if key not in self._samplers:
            scheduler = self._scheduler(key[0])
            scheduler.set_timesteps(key[1])
            self._samplers[key] = scheduler
        return self._samplers[key]

    def _predict(self, x: Tensor, timestep: Tensor, cond: DecoderCondition) -> Tensor:
        """The U-Net's ε (or clean-chunk) prediction for the noisy hand chunk x."""
        if cond.local_cond is not None:
            x = torch.cat([x, cond.local_cond.to(x.dtype)], dim=-1)
        return self.unet(x, timestep, global_cond=cond.global_cond)

    def loss(self, target: Tensor, cond: DecoderCondition, valid: Tensor | None) -> tuple[Tensor, dict]:
        target = zero_padded(target, valid)
        noise = torch.randn_like(target)
        steps = torch.randint(0, self.config.num_train_timesteps, (target.shape[0],), device=target.device)
        noisy = self.train_scheduler.add_noise(target, noise, steps)
        goal = noise if self.config.decoder_prediction_type == "epsilon" else target
        loss = masked_mean(F.mse_loss(self._predict(noisy, steps, cond), goal, reduction="none"), valid)
        return loss, {"loss_hand": loss.item()}

    def sample(self, cond: DecoderCondition) -> Tensor:
        bsz = cond.global_cond.shape[0]
        x = torch.randn(bsz, self.config.horizon, HAND_DIMS, device=cond.global_cond.device)
        scheduler = self.sampler()
        for t in scheduler.timesteps:
            out = self._predict(x, torch.full((bsz,), int(t), dtype=torch.long, device=x.device), cond)
            x = scheduler.step(out, t, x).prev_sample
        return x


class MlpHandDecoder(nn.Module):
    """The "MLP Hand" ablation: flattened condition -> 256-512-1024-512-256 (GELU) -> hand chunk, MSE."""

    def __init__(self, config, global_dim: int, local_dim: int):
        super().__init__()
        self.horizon = config.horizon
        in_dim = global_dim + config.horizon * local_dim
        self.net = mlp([in_dim, *config.mlp_decoder_dims, config.horizon * HAND_DIMS])

    def forward(self, cond: DecoderCondition) -> Tensor:
        return self.net(cond.flat()).view(-1, self.horizon, HAND_DIMS)

    def loss(self, target: Tensor, cond: DecoderCondition, valid: Tensor | None) -> tuple[Tensor, dict]:
        loss = masked_mean(F.mse_loss(self(cond), target, reduction="none"), valid)
        return loss, {"loss_hand": loss.item()}

    def sample(self, cond: DecoderCondition) -> Tensor:
        return self(cond)


def make_hand_decoder(config, global_dim: int, local_dim: int) -> nn.Module:
    cls = DiffusionHandDecoder if config.hand_decoder == "diffusion" else MlpHandDecoder
    return cls(config, global_dim, local_dim)
