"""Full-size stand-ins of the VLA assets that cannot be downloaded here: PaliGemma's prompt tokenizer (π0.5's)
and SmolVLM2-500M-Video-Instruct's config + processor (SmolVLA's VLM), written to a local directory.

With them `benchmarks/gpu_check.py` builds π0.5 / SmolVLA at their real dimensions and runs the real
preprocessor path (π0.5's state tokens, SmolVLA's newline task, the tokenizer step) offline, so a full-size
check meets the real embedding tables, sequence lengths and processor code. The architecture numbers are the
real models' (sources beside each); the tokenizers are not: each is `miniature`'s word-level tokenizer with
the real special tokens at their real ids, padded with filler tokens up to the real vocabulary size. A
prompt's ids therefore lie inside the real tables, but are not the ids the real tokenizer gives: a stand-in
is for memory and time measurements, never for results (and never for pretrained weights' prompts).
"""

from __future__ import annotations

from pathlib import Path

from lerobot_index.policy.backbones import miniature

# --- π0.5: PaliGemma's prompt tokenizer ----------------------------------------------------------------
PALIGEMMA_VOCAB_SIZE = 257_152
"""Token ids of PaliGemma's tokenizer: Gemma's 256,000 plus 1,024 `<locNNNN>` and 128 `<segNNN>` tokens.
LeRobot 0.7.1 builds π0.5's PaliGemma embedding at exactly this size (`lerobot/policies/pi05/
modeling_pi05.py`: `vlm_config_hf.text_config.vocab_size = 257152`, also `image_token_index = 257152`, the
first id past the text vocabulary)."""
PALIGEMMA_SPECIAL = {"pad_token": "<pad>", "eos_token": "<eos>", "bos_token": "<bos>", "unk_token": "<unk>"}
PALIGEMMA_SPECIAL_IDS = {"<pad>": 0, "<eos>": 1, "<bos>": 2, "<unk>": 3}
"""Gemma's SentencePiece layout (pad 0, eos 1, bos 2, unk 3); its tokenizer prepends `<bos>` to a prompt."""

# --- SmolVLA: SmolVLM2-500M-Video-Instruct -------------------------------------------------------------
# Sources (the Hub repo cannot be reached here): its config.json as quoted, with the same values, by two
# independent public test files — a SmolVLA offline-cache builder (`tests/offline_vlm_cache.py`, "verbatim
# from the model card") and an NVIDIA checkpoint-contract test ("the fields of HuggingFaceTB/SmolVLM2-500M-
# Video-Instruct that the family reads") — and a Rust test config of the same text model. The text model is
# SmolLM2-360M's architecture (960 wide, 32 layers, 15 heads, 5 KV heads, 2560 MLP) with the vocabulary grown
# from 49,152 to 49,280 by SmolVLM's added tokens.
SMOLVLM2_500M_TEXT = {
    "vocab_size": 49_280,
    "hidden_size": 960,
    "num_hidden_layers": 32,
    "num_attention_heads": 15,
    "num_key_value_heads": 5,
    "head_dim": 64,
    "intermediate_size": 2560,
    "max_position_embeddings": 8192,
    "rope_theta": 100_000,  # transformers 5 stores it as rope_parameters["rope_theta"]
    "rms_norm_eps": 1e-5,
    "pad_token_id": 2,  # <|im_end|>
}
SMOLVLM2_500M_VISION = {
    # SigLIP base patch16 at 512²: config.json states hidden 768, 12 heads, patch 16, image 512; it leaves
    # layers and MLP width to SmolVLMVisionConfig's defaults (12, 3072), the NVIDIA test asserts those two,
    # and they are SigLIP-base's (transformers' SiglipVisionConfig defaults: 768 / 3072 / 12 / 12).
    "hidden_size": 768,
    "num_hidden_layers": 12,
    "num_attention_heads": 12,
    "intermediate_size": 3072,
    "patch_size": 16,
    "image_size": 512,
}
SMOLVLM2_500M_SCALE_FACTOR = 4
"""Pixel-shuffle factor of the connector (config.json `scale_factor`)."""
SMOLVLM2_500M_IMAGE_SEQ_LEN = 64
"""Tokens per 512² image (processor_config.json): (512 / 16)² patches / 4² = 64."""
SMOLVLM2_500M_IMAGE_PROCESSOR = {
    # preprocessor_config.json, as quoted by both test files above.
    "do_image_splitting": True,
    "size": {"longest_edge": 2048},
    "max_image_size": {"longest_edge": 512},
    "resample": 1,
    "image_mean": [0.5, 0.5, 0.5],
    "image_std": [0.5, 0.5, 0.5],
}
SMOLVLM_BASIC_SPECIAL = {
    "pad_token": "<|im_end|>",
    "unk_token": "<|endoftext|>",
    "bos_token": "<|im_start|>",
    "eos_token": "<end_of_utterance>",
}
"""tokenizer_config.json's pad / unk / bos / eos (the offline-cache builder; eos 49279 also in the NVIDIA
test's generation config)."""
SMOLVLM_SPECIAL_IDS = {
    "<|endoftext|>": 0,
    "<|im_start|>": 1,
    "<|im_end|>": 2,
    "<global-img>": 49_152,
    "<fake_token_around_image>": 49_189,
    "<image>": 49_190,  # config.json image_token_id
    "<end_of_utterance>": 49_279,
}
"""The special tokens SmolVLA and the processor read, at the real tokenizer's ids (added_tokens: both test
files agree on these). The real tokenizer's other added tokens (`<row_R_col_C>` tile markers,
`<|reserved_special_token_N|>`) are left as filler: nothing here reads them."""

SMOLVLA_VLM_LAYERS = 16
"""VLM layers SmolVLA keeps (`num_vlm_layers`: LeRobot 0.7.1 SmolVLAConfig's default and smolvla_base's
config.json); our `smolvla_vlm_layers`."""
SMOLVLA_EXPERT_WIDTH_MULTIPLIER = 0.75
"""SmolVLA's action expert width relative to the VLM (`expert_width_multiplier`: LeRobot 0.7.1's default and
smolvla_base's): 0.75 x 960 = 720 wide."""


def padded_vocabulary(size: int, special_ids: dict[str, int], words: list[str]) -> dict[str, int]:
    """`size` tokens: `special_ids` at their ids, `words` at the lowest free ids, `<filler_N>` elsewhere."""
    vocab = dict(special_ids)
    if len(set(vocab.values())) != len(vocab) or max(vocab.values()) >= size:
        raise ValueError(f"special token ids must be distinct and below {size}: {special_ids}")
    taken = set(vocab.values())
    free = (i for i in range(size) if i not in taken)
    for word in dict.fromkeys(words):
        if word not in vocab:
            vocab[word] = next(free)
    vocab.update({f"<filler_{i}>": i for i in free})
    return vocab


def miniature_words() -> list[str]:
    """The miniature's vocabulary less its special tokens: numbers 0–255, instruction words, punctuation."""
    return [token for token in miniature.vocabulary() if token not in miniature.SPECIAL]


def paligemma_tokenizer():
    """A word-level stand-in of PaliGemma's tokenizer: 257,152 ids, Gemma's special ids, a leading `<bos>`."""
    vocab = padded_vocabulary(PALIGEMMA_VOCAB_SIZE, PALIGEMMA_SPECIAL_IDS, miniature_words())
    return miniature.word_level_tokenizer(vocab=vocab, basic=PALIGEMMA_SPECIAL, add_bos_token=True)


def save_paligemma_tokenizer(directory: str | Path) -> Path:
    """`paligemma_tokenizer()` (the `tokenizer_name` of a full-size `pi05` here), loadable with
    `AutoTokenizer.from_pretrained(directory)`."""
    directory = Path(directory)
    paligemma_tokenizer().save_pretrained(directory)
    return directory


def smolvlm_tokenizer():
    """A word-level stand-in of SmolVLM2's tokenizer: 49,280 ids, its special tokens at their real ids."""
    extra = miniature.SMOLVLM_SPECIAL
    vocab = padded_vocabulary(SMOLVLM2_500M_TEXT["vocab_size"], SMOLVLM_SPECIAL_IDS, miniature_words())
    length = SMOLVLM2_500M_TEXT["max_position_embeddings"]  # tokenizer_config.json's model_max_length
    return miniature.word_level_tokenizer(
        extra, vocab=vocab, basic=SMOLVLM_BASIC_SPECIAL, model_max_length=length
    )


def save_smolvlm(directory: str | Path) -> Path:
    """SmolVLM2-500M-Video-Instruct's config and processor (with `smolvlm_tokenizer()`): the `vlm_model_name`
    of a full-size `smolvla` here, loadable with `AutoConfig` / `AutoProcessor.from_pretrained(directory)`.
    The video processor keeps transformers' defaults: SmolVLA reads no video."""
    return miniature.write_smolvlm(
        directory,
        smolvlm_tokenizer(),
        text=SMOLVLM2_500M_TEXT,
        vision=SMOLVLM2_500M_VISION,
        scale_factor=SMOLVLM2_500M_SCALE_FACTOR,
        image_seq_len=SMOLVLM2_500M_IMAGE_SEQ_LEN,
        image_processor=SMOLVLM2_500M_IMAGE_PROCESSOR,
    )
