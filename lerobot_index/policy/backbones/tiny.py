"""`tiny`: a from-scratch backbone small enough to train on a 2-core CPU in minutes.

Context: one token per modality — each camera (a small conv stack + spatial softmax, whose expected
keypoint positions localise the object, as in Diffusion Policy), `observation.state`, the hand history,
`observation.environment_state` when the dataset has it (the objects' poses, as LeRobot's ACT and Diffusion
Policy read it) and the instruction (a bag of hashed words, so any task string maps to an embedding
without a tokenizer) — plus a fused token z_VLA (an MLP over all of them).

Hosted Stage-1 expert (π0's layout, shrunk): one token per chunk step, built from the noisy action and
the flow time (sinusoidal embedding, fused by an MLP as π0's `action_time_mlp`), appended to the context
tokens and run through a small pre-norm transformer; the chunk tokens are read out as the velocity.
"""

from __future__ import annotations

import re
import zlib

import torch
import torch.nn.functional as F
from lerobot.policies.common.vla_utils import create_sinusoidal_pos_embedding
from lerobot.policies.diffusion.modeling_diffusion import SpatialSoftmax
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE
from torch import Tensor, nn

from lerobot_index.features import HAND_HISTORY_KEY
from lerobot_index.policy.backbones.base import BackboneContext, IndexBackbone
from lerobot_index.policy.common import mlp, parameters_of

WORD = re.compile(r"[a-z0-9]+")


def task_word_ids(tasks: list[str], vocab_size: int) -> tuple[Tensor, Tensor]:
    """Hashed word ids and EmbeddingBag offsets of each task string. crc32 is stable across processes
    (Python's `hash` is salted per process); bucket 0 stands for an empty instruction."""
    ids: list[int] = []
    offsets: list[int] = []
    for task in tasks:
        offsets.append(len(ids))
        words = WORD.findall((task or "").lower())
        if words:
            ids.extend(1 + zlib.crc32(w.encode()) % (vocab_size - 1) for w in words)
        else:
            ids.append(0)
    return torch.tensor(ids, dtype=torch.long), torch.tensor(offsets, dtype=torch.long)


class TinyImageEncoder(nn.Module):
    """Conv stack (GroupNorm + Mish) -> spatial softmax -> linear to `dim`."""

    def __init__(self, channels: tuple[int, ...], image_size: int, keypoints: int, dim: int):
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 3
        for i, c_out in enumerate(channels):
            stride = 2 if i < 2 else 1
            kernel = 5 if i == 0 else 3
            layers += [
                nn.Conv2d(c_in, c_out, kernel, stride, kernel // 2),
                nn.GroupNorm(max(1, c_out // 16), c_out),
                nn.Mish(),
            ]
            c_in = c_out
        self.convs = nn.Sequential(*layers)
        with torch.no_grad():
            feature_shape = self.convs(torch.zeros(1, 3, image_size, image_size)).shape[1:]
        self.pool = SpatialSoftmax(tuple(feature_shape), num_kp=keypoints)
        self.out = nn.Linear(2 * keypoints, dim)

    def forward(self, image: Tensor) -> Tensor:
        return self.out(self.pool(self.convs(image)).flatten(1))


class TinyActionExpert(nn.Module):
    """Velocity network of the Stage-1 flow: context tokens + one token per chunk step -> v (B, H, A)."""

    def __init__(self, config, action_dim: int):
        super().__init__()
        d = config.dim_model
        self.dim = d
        self.action_in = nn.Linear(action_dim, d)
        self.action_time_mlp = mlp([2 * d, d, d], nn.SiLU)
        self.step_embedding = nn.Parameter(torch.zeros(config.horizon, d))
        layer = nn.TransformerEncoderLayer(
            d,
            config.expert_heads,
            config.expert_ff_dim,
            dropout=config.dropout,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        self.transformer = nn.TransformerEncoder(layer, config.expert_layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(d)
        self.action_out = nn.Linear(d, action_dim)

    def forward(self, tokens: Tensor, x_t: Tensor, time: Tensor) -> Tensor:
        # π0's period range for the flow time (min 4e-3, max 4.0).
        t_emb = create_sinusoidal_pos_embedding(time, self.dim, 4e-3, 4.0, device=x_t.device).to(x_t.dtype)
        a = self.action_in(x_t)
        a = self.action_time_mlp(torch.cat([a, t_emb[:, None].expand_as(a)], -1)) + self.step_embedding
        out = self.transformer(torch.cat([tokens, a], dim=1))[:, tokens.shape[1] :]
        return self.action_out(self.norm(out))


class TinyBackbone(IndexBackbone):
    def __init__(self, config, expert_dim: int):
        super().__init__()
        d = config.dim_model
        self.dim = d
        self.vocab_size = config.task_vocab_size
        self.image_keys = sorted(config.image_features)
        self.image_size = config.image_size
        self.cameras = nn.ModuleList(
            TinyImageEncoder(
                config.vision_channels,
                config.image_size or config.image_features[key].shape[-1],
                config.spatial_keypoints,
                d,
            )
            for key in self.image_keys
        )
        state = config.input_features.get(OBS_STATE)
        hist = config.input_features.get(HAND_HISTORY_KEY)
        self.state_mlp = mlp([state.shape[0], d, d]) if state is not None else None
        self.hist_mlp = mlp([hist.shape[0], d, d]) if hist is not None else None
        env = config.input_features.get(OBS_ENV_STATE) if config.use_environment_state else None
        self.env_state_mlp = mlp([env.shape[0], d, d]) if env is not None else None
        self.task_embedding = nn.EmbeddingBag(self.vocab_size, d, mode="mean")
        n_tokens = len(self.image_keys) + 1 + sum(m is not None for m in (state, hist, env))
        self.modality_embedding = nn.Parameter(torch.zeros(n_tokens + 1, d))
        self.fuse = mlp([n_tokens * d, 2 * d, d])
        self.expert = TinyActionExpert(config, expert_dim) if expert_dim else None

    def _image(self, image: Tensor) -> Tensor:
        if self.image_size is not None and image.shape[-1] != self.image_size:
            image = F.interpolate(image, size=(self.image_size, self.image_size), mode="bilinear")
        return image

    def encode(self, batch: dict[str, Tensor]) -> BackboneContext:
        cameras = zip(self.image_keys, self.cameras, strict=True)
        tokens = [enc(self._image(batch[key])) for key, enc in cameras]
        if self.state_mlp is not None:
            tokens.append(self.state_mlp(batch[OBS_STATE]))
        if self.hist_mlp is not None:
            tokens.append(self.hist_mlp(batch[HAND_HISTORY_KEY]))
        if self.env_state_mlp is not None:
            tokens.append(self.env_state_mlp(batch[OBS_ENV_STATE]))
        bsz = tokens[0].shape[0]
        task = batch.get("task")
        tasks = [task] * bsz if task is None or isinstance(task, str) else list(task)
        ids, offsets = task_word_ids(tasks, self.vocab_size)
        tokens.append(self.task_embedding(ids.to(tokens[0].device), offsets.to(tokens[0].device)))
        stacked = torch.stack(tokens, dim=1)
        z = self.fuse(stacked.flatten(1))
        all_tokens = torch.cat([stacked, z[:, None]], dim=1) + self.modality_embedding
        return BackboneContext(tokens=all_tokens, z=z)

    def velocity(self, context: BackboneContext, x_t: Tensor, time: Tensor) -> Tensor:
        if self.expert is None:
            raise RuntimeError("this backbone was built without a Stage-1 expert (direct projection)")
        return self.expert(context.tokens, x_t, time)

    def encoder_parameters(self) -> list[nn.Parameter]:
        return [p for name, p in self.named_parameters() if not name.startswith("expert.")]

    def expert_parameters(self) -> list[nn.Parameter]:
        return parameters_of(self.expert)
