"""The full-size stand-ins (`standins`): PaliGemma's prompt tokenizer and SmolVLM2-500M's config + processor
load offline through transformers' Auto classes, at the real vocabulary sizes and dimensions. Beyond the
constants, each is checked against what LeRobot builds from it, on the meta device (shapes only, no memory):
π0.5's PaliGemma token table, and SmolVLA's expert width and parameter count, which must be smolvla_base's."""

import pytest
import torch
from transformers import AutoConfig, AutoProcessor, AutoTokenizer

from lerobot_index.configuration_index import IndexConfig
from lerobot_index.policy.backbones import standins

PROMPT = "Task: lift the red cube, State: 0 128 255;\nAction: "
SMOLVLA_BASE_PARAMETERS = 450_046_176
"""lerobot/smolvla_base's parameter count (its model card's safetensors total; a fine-tune of it, 2chan's
beverage-smolvla, reports the same 450,046,176)."""


@pytest.fixture(scope="module")
def paligemma(tmp_path_factory):
    return AutoTokenizer.from_pretrained(standins.save_paligemma_tokenizer(tmp_path_factory.mktemp("pg")))


@pytest.fixture(scope="module")
def smolvlm(tmp_path_factory):
    return standins.save_smolvlm(tmp_path_factory.mktemp("smolvlm"))


def test_paligemma_stand_in_has_the_real_vocabulary_and_tokenizes_a_prompt_inside_it(paligemma):
    assert len(paligemma) == standins.PALIGEMMA_VOCAB_SIZE == 257_152
    assert (paligemma.pad_token_id, paligemma.eos_token_id, paligemma.bos_token_id) == (0, 1, 2)
    assert paligemma.unk_token_id == 3
    ids = paligemma(PROMPT)["input_ids"]
    assert ids[0] == paligemma.bos_token_id  # Gemma's tokenizer prepends <bos>
    assert all(0 <= i < len(paligemma) for i in ids)
    assert paligemma.unk_token_id not in ids  # every word and state bin of π0.5's prompt is in it
    tokens = paligemma.convert_ids_to_tokens(ids)
    assert tokens[:3] == ["<bos>", "task", ":"] and {"0", "128", "255"} <= set(tokens)


def test_paligemma_stand_in_fills_pi05s_token_table(paligemma):
    """Independent of the constant: π0.5 as LeRobot builds it at full size (meta device) embeds exactly
    as many token ids as the stand-in has."""
    from lerobot.policies.pi05.modeling_pi05 import PI05Policy

    from lerobot_index.policy.backbones.pi05 import pi05_config
    from tests.policy.factories import small_config

    cfg = pi05_config(small_config(backbone="pi05", vla_image_size=224), action_dim=7)
    cfg.device = "meta"
    with torch.device("meta"):
        policy = PI05Policy(cfg)
    table = policy.model.paligemma_with_expert.paligemma.model.language_model.embed_tokens
    assert table.num_embeddings == len(paligemma)


def test_smolvlm_stand_in_loads_offline_at_the_real_dimensions(smolvlm):
    config = AutoConfig.from_pretrained(smolvlm)
    processor = AutoProcessor.from_pretrained(smolvlm)
    text, vision = config.text_config, config.vision_config
    assert (config.model_type, text.model_type, vision.model_type) == ("smolvlm", "llama", "smolvlm_vision")
    for name, value in standins.SMOLVLM2_500M_TEXT.items():
        got = text.rope_parameters["rope_theta"] if name == "rope_theta" else getattr(text, name)
        assert got == value, name
    for name, value in standins.SMOLVLM2_500M_VISION.items():
        assert getattr(vision, name) == value, name
    assert config.scale_factor == standins.SMOLVLM2_500M_SCALE_FACTOR == 4
    assert processor.image_seq_len == standins.SMOLVLM2_500M_IMAGE_SEQ_LEN
    # The numbers agree with each other: heads x head_dim is the width, and an image's tokens are its
    # patches after the pixel shuffle.
    assert text.num_attention_heads * text.head_dim == text.hidden_size == 960
    patches = (vision.image_size // vision.patch_size) ** 2
    assert processor.image_seq_len == patches // config.scale_factor**2 == 64
    assert processor.image_processor.max_image_size == {"longest_edge": vision.image_size}


def test_smolvlm_stand_in_tokenizer_has_smolvlms_special_tokens_and_vocabulary(smolvlm):
    config = AutoConfig.from_pretrained(smolvlm)
    tokenizer = AutoProcessor.from_pretrained(smolvlm).tokenizer
    assert len(tokenizer) == config.text_config.vocab_size == 49_280
    assert tokenizer.image_token_id == config.image_token_id == 49_190
    assert (tokenizer.fake_image_token_id, tokenizer.global_image_token_id) == (49_189, 49_152)
    assert (tokenizer.bos_token_id, tokenizer.pad_token_id, tokenizer.eos_token_id) == (1, 2, 49_279)
    ids = tokenizer("lift the red cube\n")["input_ids"]
    assert len(ids) == 4 and all(0 <= i < len(tokenizer) for i in ids)
    assert tokenizer.unk_token_id not in ids


def test_smolvla_built_from_the_stand_in_is_smolvla_base(smolvlm):
    """Independent of the constants: SmolVLA as LeRobot builds it from the stand-in (meta device) keeps 16
    VLM layers, has a 720-wide expert (0.75 x 960) and smolvla_base's exact parameter count."""
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.smolvla.configuration_smolvla import SmolVLAConfig
    from lerobot.policies.smolvla.modeling_smolvla import SmolVLAPolicy

    assert SmolVLAConfig().num_vlm_layers == standins.SMOLVLA_VLM_LAYERS == IndexConfig().smolvla_vlm_layers
    assert SmolVLAConfig().expert_width_multiplier == standins.SMOLVLA_EXPERT_WIDTH_MULTIPLIER
    cfg = SmolVLAConfig(vlm_model_name=str(smolvlm), load_vlm_weights=False, device="cpu", push_to_hub=False)
    cfg.input_features = {
        "observation.images.top": PolicyFeature(FeatureType.VISUAL, (3, 512, 512)),
        "observation.state": PolicyFeature(FeatureType.STATE, (6,)),
    }
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (6,))}
    with torch.device("meta"):
        policy = SmolVLAPolicy(cfg)
    vlm_with_expert = policy.model.vlm_with_expert
    assert vlm_with_expert.num_vlm_layers == 16
    assert vlm_with_expert.expert_hidden_size == 720
    assert sum(p.numel() for p in policy.parameters()) == SMOLVLA_BASE_PARAMETERS
