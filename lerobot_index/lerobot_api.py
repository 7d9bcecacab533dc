"""Every use of a LeRobot name that is not public API, in one place.

Checked against LeRobot 0.7.1 (the supported range is `lerobot>=0.7.1,<0.8`, pyproject.toml). Each
function says which private name it stands for, so a LeRobot upgrade is reviewed here and nowhere else;
`tests/policy/test_lerobot_api.py` exercises every one of them. Imports are deferred: `lerobot_index` is
imported by every `lerobot-*` command, and most of these pull in a policy's modeling code.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from typing import Any

CHECKED_LEROBOT_VERSION = "0.7.1"

_PI05_BUILD_LOCK = threading.Lock()


def gym_settings(env_config, instruction: str) -> dict[str, Any]:
    """`lerobot.envs.configs._gym_settings`: the sim settings of a gym env with delta actions, whose
    `task_description` (the policy's language prompt) is `instruction`."""
    from lerobot.envs.configs import _gym_settings

    return _gym_settings(env_config, "delta", instruction=instruction)


def make_noise_scheduler(name: str, **kwargs):
    """`lerobot.policies.diffusion.modeling_diffusion._make_noise_scheduler`: Diffusion Policy's DDPM / DDIM
    scheduler from its config fields, so InDex's decoder schedules noise exactly as LeRobot's DP does."""
    from lerobot.policies.diffusion.modeling_diffusion import _make_noise_scheduler

    return _make_noise_scheduler(name, **kwargs)


def runtime_dataset_meta(policy_config) -> Any | None:
    """`PreTrainedConfig._runtime_dataset_meta`: the dataset metadata `make_policy` leaves on the config.
    `lerobot-train` passes `dataset_meta` to processor factories only for reward models; policies read it
    from here."""
    return getattr(policy_config, "_runtime_dataset_meta", None)


def pi05_preprocess_images(policy, batch: dict) -> tuple[list, list]:
    """`PI05Policy._preprocess_images`: π0.5's camera resize / normalisation and per-camera masks."""
    return policy._preprocess_images(batch)


def pi05_fix_state_dict_keys(policy, state: dict) -> dict:
    """`PI05Policy._fix_pytorch_state_dict_keys`: the openpi key fixes of `PI05Policy.from_pretrained`."""
    return policy._fix_pytorch_state_dict_keys(state, policy.config)


def use_eager_attention(hf_model) -> None:
    """transformers' `config._attn_implementation = "eager"`, as `PI05Pytorch.sample_actions` sets it for a
    cached prefix pass (the action expert reads the cache)."""
    hf_model.config._attn_implementation = "eager"


@contextlib.contextmanager
def pi05_model_sizes(gemma: dict, siglip: dict) -> Iterator[None]:
    """While a `PI05Policy` is constructed: every Gemma variant at the sizes `gemma` (GemmaConfig fields)
    and PaliGemma's vision tower with the `siglip` fields. π0.5's sizes are module globals of
    `lerobot.policies.pi05.modeling_pi05` (`get_gemma_config`, `CONFIG_MAPPING`); they are swapped under a
    lock and put back afterwards."""
    import lerobot.policies.pi05.modeling_pi05 as pi05

    mapping = pi05.CONFIG_MAPPING

    class Sizes:
        def __getitem__(self, key):
            if key != "paligemma":
                return mapping[key]

            def paligemma(**kwargs):
                hf_config = mapping["paligemma"](**kwargs)
                for name, value in siglip.items():
                    setattr(hf_config.vision_config, name, value)
                return hf_config

            return paligemma

    with _PI05_BUILD_LOCK:
        original = pi05.get_gemma_config, pi05.CONFIG_MAPPING
        pi05.get_gemma_config = lambda variant: pi05.GemmaConfig(**gemma)
        pi05.CONFIG_MAPPING = Sizes()
        try:
            yield
        finally:
            pi05.get_gemma_config, pi05.CONFIG_MAPPING = original
