"""`IndexConfig`: the LeRobot policy type `index` (`lerobot-train --policy.type=index`).

InDex factorises a 12-D dexterous action `[a_eef(6), q_hand(6)]` into Stage 1 (a flow-matching head over
the 7-D chunk `[a_eef, s_γ]`, hosted by a backbone) and Stage 2 (a conditional diffusion decoder for the
8×6 hand chunk, conditioned on the *predicted* Stage-1 chunks). The paper's baselines and ablations are
switches of this one config (`head`, `use_gamma`, `vision_only`, `hand_decoder`, `stage`); each has a
preset in `policies_configs/`.

Importing this module registers the type; it imports no model code (LeRobot imports `modeling_index` and
`processor_index` by name when it needs them).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig
from lerobot.optim.schedulers import (
    ConstantWithWarmupSchedulerConfig,
    CosineDecayWithWarmupSchedulerConfig,
    LRSchedulerConfig,
)
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE

from lerobot_index.features import EEF_DIMS, HAND_DIMS

STAGES = ("1", "2", "joint")
HEADS = ("index", "native", "direct_projection")
HAND_DECODERS = ("diffusion", "mlp")
BACKBONES = ("tiny", "pi05", "smolvla")
VLA_BACKBONES = ("pi05", "smolvla")
PI05_SIZES = ("full", "tiny")
VLA_DTYPES = ("float32", "bfloat16")
NOISE_SCHEDULERS = ("DDPM", "DDIM")
PREDICTION_TYPES = ("epsilon", "sample")


@PreTrainedConfig.register_subclass("index")
@dataclass
class IndexConfig(PreTrainedConfig):
    """Configuration of the InDex policy and its variants. Defaults are the paper's full model on the
    embedded `tiny` backbone (trains on a CPU in minutes)."""

    # --- Inputs and chunking -------------------------------------------------------------------------
    n_obs_steps: int = 1
    """Observation frames per query. Only 1: proprioceptive history comes in `observation.hand_history`."""
    horizon: int = 8
    """Predicted chunk length H (control steps) of both stages."""
    n_action_steps: int = 6
    """Actions of each chunk executed before the next query (the paper: 6 of 8 at 30 Hz)."""
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ENV": NormalizationMode.MEAN_STD,
            # [-1, 1]: the DDPM decoder clips its samples to this range (Diffusion Policy's convention).
            "ACTION": NormalizationMode.MIN_MAX,
        }
    )
    """Normalisation per feature type. Both stages work in the normalised action space. With
    `backbone="pi05"` a MEAN_STD state becomes MIN_MAX (π0.5 bins the normalised state over [-1, 1])."""

    hand: str = "fdh6"
    """Hand model the policy is trained for: its γ targets' hand (an annotated dataset's calibration must
    name the same hand) and the hand `lerobot-index eval` checks the env against."""

    # --- Variant switches (the paper's ablations) ----------------------------------------------------
    head: str = "index"
    """"index" (Stage 1 EEF–γ flow + Stage 2 hand decoder), "native" (one 12-D flow head with π0's
    velocity loss, no γ, no decoder) or "direct_projection" (3-layer GELU MLP from the final hidden state
    to the 12-D chunk, MSE)."""
    use_gamma: bool = True
    """Predict γ in Stage 1 and condition the decoder on γ̂ (False: the paper's "w/o γ")."""
    vision_only: bool = False
    """Decoder conditioned on z_VLA and q_hist only, without the Stage-1 chunks (the paper's
    "Vision-only")."""
    hand_decoder: str = "diffusion"
    """Stage-2 decoder: "diffusion" (DDPM ε-prediction U-Net) or "mlp" (256-512-1024-512-256, MSE)."""

    # --- Training stages -----------------------------------------------------------------------------
    stage: str = "1"
    """"1" (Stage-1 loss only), "2" (decoder loss; starts from a Stage-1 checkpoint) or "joint" (both
    losses, all modules at `lr`: the paper's "Coupled" when trained from scratch)."""
    stage1_checkpoint: str | None = None
    """Stage 2 only: a `pretrained_model/` folder whose weights initialise a fresh run. Alternatively start
    Stage 2 with `--policy.path=<stage-1 checkpoint> --policy.stage=2`."""
    freeze_backbone_steps: int = 0
    """Stage 1: backbone encoder frozen for this many optimizer steps (paper: 5k with a pretrained VLM;
    0 for the `tiny` backbone, which starts from random weights)."""

    # --- Backbone ------------------------------------------------------------------------------------
    backbone: str = "tiny"
    """Context encoder hosting the Stage-1 expert: "tiny" (from scratch, CPU-sized), "pi05" (LeRobot's π0.5:
    its VLM for z_VLA, its action expert as Stage 1) or "smolvla" (LeRobot's SmolVLA, the same way)."""
    image_size: int | None = 64
    """`tiny` backbone: cameras are resized to this square size; None keeps the dataset's size."""
    vision_channels: tuple[int, ...] = (32, 64, 64)
    """Conv channels per camera; the first two convs have stride 2, the others stride 1."""
    spatial_keypoints: int = 32
    """Spatial-softmax keypoints per camera (the image feature is their 2-D expected positions)."""
    dim_model: int = 128
    """Width of the context tokens, z_VLA and the Stage-1 expert."""
    task_vocab_size: int = 512
    """Hash buckets of the bag-of-words task embedding."""
    dropout: float = 0.0
    """Dropout in the Stage-1 expert's transformer layers."""
    use_environment_state: bool = True
    """`tiny` backbone: read `observation.environment_state` (the objects' poses; `lerobot-index convert
    --environment-state`) as one more context token when the dataset has it. A from-scratch image encoder
    does not learn to localise the object from a few dozen demonstrations, the pretrained VLA the paper
    assumes does; False: cameras, proprioception and instruction only, whatever the dataset holds."""

    # --- Pretrained VLA backbones (pi05, smolvla) ------------------------------------------------------
    pretrained_backbone_path: str | None = None
    """LeRobot checkpoint of the VLA whose weights start the backbone: a Hub id ("lerobot/pi05_base",
    "lerobot/smolvla_base") or a local directory with its `model.safetensors`. None: random weights. Only
    read for a fresh policy (a saved InDex checkpoint holds the backbone's weights itself)."""
    pi05_size: str = "full"
    """pi05: "full" (PaliGemma 2B + Gemma 300M expert) or "tiny" (a random miniature of the same code, for
    offline tests and CPU smoke runs)."""
    vlm_model_name: str = "HuggingFaceTB/SmolVLM2-500M-Video-Instruct"
    """smolvla: the VLM (Hub id or local directory) whose config and processor build SmolVLA's VLM."""
    smolvla_vlm_layers: int = 16
    """smolvla: VLM layers kept (SmolVLA's `num_vlm_layers`; smolvla_base uses 16)."""
    tokenizer_name: str | None = None
    """Tokenizer of the prompt (Hub id or local directory); None: the VLA's own (PaliGemma's for pi05,
    `vlm_model_name` for smolvla)."""
    tokenizer_max_length: int | None = None
    """Prompt tokens (padded); None: the VLA's default (200 for pi05, 48 for smolvla)."""
    vla_image_size: int | None = None
    """Square size the cameras are resized (with padding) to for the VLA; None: its default (224 for pi05,
    512 for smolvla)."""
    vla_dtype: str = "float32"
    """Precision of the VLA's transformer weights: "float32" or "bfloat16" (vision tower and norms stay
    float32, as in LeRobot)."""
    gradient_checkpointing: bool = False
    """VLA backbones: keep only the inputs of the VLM prefix pass and of each expert pass for the backward
    pass, and recompute their activations there (memory for time; most useful in Stage 2, whose Stage-1
    sampling holds `num_flow_steps` expert passes)."""
    lora_rank: int = 0
    """LoRA rank of the adapters injected into the VLA's action expert (0: no LoRA, the expert trains in
    full). With adapters, the expert's other weights stay frozen."""
    lora_alpha: int = 32
    """LoRA α (the adapters' scale is α / rank)."""
    lora_target_modules: str | None = None
    """Regex (PEFT `target_modules`, names inside the VLA) of the adapted layers; None: the expert's
    attention and MLP projections and the action/time projections."""

    # --- Stage 1: EEF–γ flow head --------------------------------------------------------------------
    expert_layers: int = 2
    """Transformer layers of the Stage-1 action expert (context tokens + one token per chunk step)."""
    expert_heads: int = 4
    """Attention heads of the Stage-1 expert."""
    expert_ff_dim: int = 256
    """Feed-forward width of the Stage-1 expert."""
    num_flow_steps: int = 10
    """Euler steps from noise (t = 1) to the chunk (t = 0), in training (Stage 2) as in deployment."""
    time_sampling_beta_alpha: float = 1.5
    """π0's flow time t ~ Beta(α, β)·scale + offset: α."""
    time_sampling_beta_beta: float = 1.0
    """β of the time distribution."""
    time_sampling_scale: float = 0.999
    """Scale of the time distribution."""
    time_sampling_offset: float = 0.001
    """Offset of the time distribution (keeps t > 0, so x̂0 = x_t − t·v̂ stays well defined)."""
    lambda_pos: float = 500.0
    """Weight of ‖p* − p̂‖² (EEF translation, normalised space, on the clean estimate)."""
    lambda_rot: float = 10.0
    """Weight of ‖r* − r̂‖² (EEF rotation)."""
    lambda_intent: float = 1.0
    """Weight of BCE_logit(ŝ_γ, γ*)."""
    gamma_label_smoothing: float = 0.05
    """ε of the γ channel: the BCE target is ε + (1 − 2ε)·γ*, so its optimum logit is finite and the
    flow's x0 can hold it (see `lerobot_index.policy.flow_head`). In (0, 0.5)."""
    gamma_logit_scale: float = 3.0
    """κ: the γ channel of the flow holds s_γ / κ, a unit-scale value like the normalised EEF dims."""

    # --- Stage 2: hand decoder -----------------------------------------------------------------------
    stage1_in_graph: bool = True
    """Stage 2 back-propagates through the sampled Stage-1 chunks into Stage 1 and the backbone, which
    train at `upstream_lr` (the paper: they "remain in the graph"). False samples the chunks without a
    gradient (the backbone still learns through z_VLA): the flow expert then stays as Stage 1 left it,
    and a CPU update of the tiny backbone costs ~2.5x less (benchmarks/README.md)."""
    decoder_down_dims: tuple[int, ...] = (64, 128)
    """U-Net channels per level (LeRobot's DiffusionConditionalUnet1d); horizon % 2**levels == 0."""
    decoder_kernel_size: int = 3
    """U-Net conv kernel size."""
    decoder_n_groups: int = 8
    """GroupNorm groups in the U-Net blocks."""
    decoder_step_embed_dim: int = 64
    """Width of the diffusion-step embedding."""
    decoder_film_scale: bool = True
    """FiLM scale and bias (else bias only) from the global condition."""
    mlp_decoder_dims: tuple[int, ...] = (256, 512, 1024, 512, 256)
    """Hidden widths of the "mlp" hand decoder."""
    num_train_timesteps: int = 100
    """DDPM forward-process steps."""
    decoder_prediction_type: str = "epsilon"
    """What the U-Net predicts: "epsilon" (the noise, DDPM's and LeRobot Diffusion Policy's default) or
    "sample" (the clean hand chunk), which holds up better under few-step DDIM sampling."""
    noise_scheduler: str = "DDPM"
    """Sampler at inference: "DDPM" or "DDIM" (same trained model; DDIM allows fewer steps)."""
    num_inference_steps: int | None = None
    """Denoising steps at inference; None = num_train_timesteps (the paper: 100 DDPM)."""
    beta_schedule: str = "squaredcos_cap_v2"
    """diffusers beta schedule."""
    beta_start: float = 1e-4
    """diffusers beta_start."""
    beta_end: float = 0.02
    """diffusers beta_end."""
    clip_sample: bool = True
    """Clip denoised samples to ±clip_sample_range (the normalised [-1, 1] action range)."""
    clip_sample_range: float = 1.0
    """Clip range of the denoised samples."""
    lambda_hand: float = 1.0
    """Weight of the decoder loss (relevant in "joint", where it adds to the Stage-1 loss)."""

    # --- direct_projection baseline ------------------------------------------------------------------
    projection_dims: tuple[int, ...] = (512, 512, 512)
    """Hidden widths of the direct-projection MLP (GELU)."""

    # --- Inference -----------------------------------------------------------------------------------
    gamma_shift: int = 0
    """Timing intervention (control steps): negative advances, positive delays γ̂ while â_eef is unchanged.
    A delay reads the γ̂ predicted for earlier executed steps (any length, from the episode start on); an
    advance reads ahead within the chunk and holds its last value beyond the horizon."""

    # --- Optimisation --------------------------------------------------------------------------------
    lr: float = 1e-4
    """Stage 1: trainable (Stage-1 head) LR; "joint": LR of every module."""
    backbone_lr: float = 1e-4
    """Stage 1: backbone encoder LR once unfrozen."""
    decoder_lr: float = 1e-4
    """Stage 2: hand-decoder LR."""
    upstream_lr: float = 1e-6
    """Stage 2: LR of the backbone and Stage-1 head, reached through the predicted conditions."""
    weight_decay: float = 1e-6
    """AdamW weight decay."""
    grad_clip_norm: float = 10.0
    """Gradient clipping norm (applied by lerobot-train)."""
    scheduler_warmup_steps: int = 0
    """Linear LR warm-up steps."""
    scheduler_decay_steps: int = 0
    """After warm-up: 0 keeps every LR constant (the paper states no schedule); N > 0 decays each LR along a
    cosine to `scheduler_min_lr_ratio` of itself by step N and holds it there (π0's schedule). A long run
    on a small dataset settles lower with a decay than at a constant LR."""
    scheduler_min_lr_ratio: float = 0.1
    """Final LR of the cosine decay, as a fraction of each module's LR."""

    def __post_init__(self):
        super().__post_init__()
        self.stage = str(self.stage)
        choices = {
            "stage": (self.stage, STAGES),
            "head": (self.head, HEADS),
            "hand_decoder": (self.hand_decoder, HAND_DECODERS),
            "backbone": (self.backbone, BACKBONES),
            "noise_scheduler": (self.noise_scheduler, NOISE_SCHEDULERS),
            "decoder_prediction_type": (self.decoder_prediction_type, PREDICTION_TYPES),
        }
        choices["pi05_size"] = (self.pi05_size, PI05_SIZES)
        choices["vla_dtype"] = (self.vla_dtype, VLA_DTYPES)
        for name, (value, allowed) in choices.items():
            if value not in allowed:
                raise ValueError(f"IndexConfig.{name}={value!r}; expected one of {allowed}")
        if self.n_obs_steps != 1:
            raise ValueError(f"IndexConfig.n_obs_steps={self.n_obs_steps}; only 1 is supported")
        if self.horizon < 1 or not 1 <= self.n_action_steps <= self.horizon:
            raise ValueError(
                f"need 1 <= n_action_steps <= horizon; got n_action_steps={self.n_action_steps}, "
                f"horizon={self.horizon}"
            )
        levels = len(self.decoder_down_dims)
        if self.horizon % 2**levels != 0:  # LeRobot's DiffusionConfig rule for its U-Net
            raise ValueError(
                f"horizon={self.horizon} must be a multiple of 2**len(decoder_down_dims) = {2**levels}"
            )
        if not 0.0 < self.gamma_label_smoothing < 0.5:
            raise ValueError(f"gamma_label_smoothing={self.gamma_label_smoothing} must be in (0, 0.5)")
        if self.gamma_logit_scale <= 0:
            raise ValueError(f"gamma_logit_scale={self.gamma_logit_scale} must be positive")
        for name in ("num_flow_steps", "num_train_timesteps", "dim_model", "spatial_keypoints"):
            if getattr(self, name) < 1:
                raise ValueError(f"IndexConfig.{name}={getattr(self, name)} must be >= 1")
        if self.num_inference_steps is not None and not 1 <= self.num_inference_steps <= (
            self.num_train_timesteps
        ):
            raise ValueError(
                f"num_inference_steps={self.num_inference_steps} must be in [1, num_train_timesteps="
                f"{self.num_train_timesteps}]"
            )
        if self.freeze_backbone_steps < 0:
            raise ValueError(f"freeze_backbone_steps={self.freeze_backbone_steps} must be >= 0")
        if self.scheduler_decay_steps < 0 or not 0.0 <= self.scheduler_min_lr_ratio <= 1.0:
            raise ValueError(
                f"scheduler_decay_steps={self.scheduler_decay_steps} must be >= 0 and scheduler_min_lr_ratio="
                f"{self.scheduler_min_lr_ratio} in [0, 1]"
            )
        if self.head != "index" and self.stage != "1":
            raise ValueError(f"head={self.head!r} has a single training stage; got stage={self.stage!r}")
        if self.lora_rank < 0:
            raise ValueError(f"lora_rank={self.lora_rank} must be >= 0")
        if self.lora_rank and self.backbone not in VLA_BACKBONES:
            raise ValueError(
                f"lora_rank applies to the VLA backbones {VLA_BACKBONES}; got backbone={self.backbone!r}"
            )
        if self.gradient_checkpointing and self.backbone not in VLA_BACKBONES:
            raise ValueError(f"gradient_checkpointing applies to the VLA backbones {VLA_BACKBONES}")
        if self.backbone == "pi05" and self.normalization_mapping.get("STATE") == NormalizationMode.MEAN_STD:
            # π0.5 writes the normalised state into its prompt as 256 bins over [-1, 1].
            self.normalization_mapping = {**self.normalization_mapping, "STATE": NormalizationMode.MIN_MAX}
        if self.dim_model % self.expert_heads != 0:
            raise ValueError(
                f"dim_model={self.dim_model} must be divisible by expert_heads={self.expert_heads}"
            )

    # --- What the variant needs ----------------------------------------------------------------------
    @property
    def predicts_gamma(self) -> bool:
        """Stage 1 has a γ channel (so training batches need the γ processor's target)."""
        return self.head == "index" and self.use_gamma

    @property
    def stage1_dim(self) -> int:
        """Channels of the Stage-1 flow: 7 ([a_eef, s_γ]), 6 (w/o γ) or 12 (native)."""
        if self.head == "native":
            return EEF_DIMS + HAND_DIMS
        return EEF_DIMS + int(self.use_gamma)

    # --- LeRobot's abstract members ------------------------------------------------------------------
    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> list[int]:
        return list(range(self.horizon))

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamWConfig:
        # Per-module LRs come from IndexPolicy.get_optim_params; this `lr` is the default group's.
        return AdamWConfig(lr=self.lr, weight_decay=self.weight_decay, grad_clip_norm=self.grad_clip_norm)

    def get_scheduler_preset(self) -> LRSchedulerConfig:
        # Both are LambdaLRs: they scale every param group's own LR, so the per-module ratios are kept.
        if not self.scheduler_decay_steps:
            return ConstantWithWarmupSchedulerConfig(num_warmup_steps=self.scheduler_warmup_steps)
        return CosineDecayWithWarmupSchedulerConfig(
            num_warmup_steps=self.scheduler_warmup_steps,
            num_decay_steps=self.scheduler_decay_steps,
            peak_lr=1.0,
            decay_lr=self.scheduler_min_lr_ratio,
        )

    def validate_features(self) -> None:
        action = self.action_feature
        if action is None or action.shape != (EEF_DIMS + HAND_DIMS,):
            shape = None if action is None else action.shape
            raise ValueError(f"InDex needs a 12-D `action` ([a_eef(6), q_hand(6)]); got {shape}")
        if self.backbone in VLA_BACKBONES and not self.image_features:
            raise ValueError(
                f"the {self.backbone} backbone needs at least one camera (observation.images.*) among "
                "input_features; a state-only dataset trains with --policy.backbone=tiny"
            )
        reads = [*self.image_features, *(k for k in (OBS_STATE, OBS_ENV_STATE) if k in self.input_features)]
        if not reads:
            raise ValueError(
                "InDex needs a camera, observation.state or observation.environment_state to read"
            )
