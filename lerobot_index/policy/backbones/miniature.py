"""Miniature VLA assets, written to a local directory: a word-level tokenizer and a SmolVLM (config +
processor). Nothing here is downloaded, so the `pi05` / `smolvla` backbones can be built, trained, saved
and reloaded offline (the tests, CPU smoke runs) through the same `from_pretrained(<dir>)` code paths a
Hub id takes. The weights are random: a miniature is for plumbing, never for results. The full-size
stand-ins (`standins`) are built from the same tokenizer and SmolVLM writer.
"""

from __future__ import annotations

from pathlib import Path

SPECIAL = ["<pad>", "<unk>", "<bos>", "<eos>"]
SMOLVLM_SPECIAL = {
    "fake_image_token": "<fake_token_around_image>",
    "image_token": "<image>",
    "global_image_token": "<global-img>",
    "end_of_utterance_token": "<end_of_utterance>",
}
WORDS = (
    *("task", "state", "action", "lift", "pick", "place", "stack", "nut", "assembly", "round", "can"),
    *("cube", "red", "green", "block", "on", "top", "of", "the", "a", "and", "to", "in", "into", "with"),
    *("up", "hand", "arm", "grasp", "move", "it"),
)
PUNCTUATION = list(":;,.!?-_'\"()[]{}/")
TINY_SMOLVLM = {
    "text": {
        "hidden_size": 64,
        "num_hidden_layers": 2,
        "num_attention_heads": 4,
        "num_key_value_heads": 2,
        "head_dim": 16,
        "intermediate_size": 128,
    },
    "vision": {
        "hidden_size": 32,
        "num_hidden_layers": 1,
        "num_attention_heads": 2,
        "intermediate_size": 64,
        "patch_size": 16,
    },
    "image_size": 64,
    "image_seq_len": 4,
}


def vocabulary(extra: list[str] = ()) -> dict[str, int]:
    """Special tokens, the numbers 0–255 (π0.5's state bins), instruction words, punctuation."""
    tokens = [*SPECIAL, *extra, *map(str, range(256)), *WORDS, *PUNCTUATION]
    return {token: i for i, token in enumerate(dict.fromkeys(tokens))}


BASIC_SPECIAL = {"pad_token": "<pad>", "unk_token": "<unk>", "bos_token": "<bos>", "eos_token": "<eos>"}
"""The miniature's pad / unk / bos / eos tokens (`SPECIAL`), as `PreTrainedTokenizerFast` arguments."""


def word_level_tokenizer(
    extra_special: dict[str, str] | None = None,
    *,
    vocab: dict[str, int] | None = None,
    basic: dict[str, str] = BASIC_SPECIAL,
    **kwargs,
):
    """A `PreTrainedTokenizerFast`, word level over `vocab` (default: `vocabulary()` with `extra_special`'s
    tokens; lower-cased, split on whitespace and punctuation). `extra_special` names special tokens
    (`fake_image_token` -> `<fake_token_around_image>`, ...), `basic` the pad / unk / bos / eos tokens; all
    must be in `vocab`. `kwargs` go to the tokenizer."""
    from tokenizers import Tokenizer, normalizers, pre_tokenizers
    from tokenizers.models import WordLevel
    from transformers import PreTrainedTokenizerFast

    special = list((extra_special or {}).values())
    backend = Tokenizer(WordLevel(vocab or vocabulary(special), unk_token=basic["unk_token"]))
    backend.normalizer = normalizers.Lowercase()
    backend.pre_tokenizer = pre_tokenizers.Sequence(
        [pre_tokenizers.WhitespaceSplit(), pre_tokenizers.Punctuation()]
    )
    if extra_special:
        kwargs["extra_special_tokens"] = extra_special
    return PreTrainedTokenizerFast(
        tokenizer_object=backend,
        **basic,
        additional_special_tokens=special or None,
        **kwargs,
    )


def save_tokenizer(directory: str | Path) -> Path:
    """A miniature prompt tokenizer (the `tokenizer_name` of a miniature `pi05`), loadable with
    `AutoTokenizer.from_pretrained(directory)`."""
    directory = Path(directory)
    word_level_tokenizer().save_pretrained(directory)
    return directory


def save_smolvlm(directory: str | Path) -> Path:
    """A miniature SmolVLM (config + processor; `vlm_model_name` of a miniature `smolvla`), loadable with
    `AutoConfig` / `AutoProcessor.from_pretrained(directory)`."""
    tokenizer = word_level_tokenizer(SMOLVLM_SPECIAL)
    size = TINY_SMOLVLM["image_size"]
    return write_smolvlm(
        directory,
        tokenizer,
        text={"vocab_size": len(tokenizer), **TINY_SMOLVLM["text"]},
        vision={"image_size": size, **TINY_SMOLVLM["vision"]},
        scale_factor=2,
        image_seq_len=TINY_SMOLVLM["image_seq_len"],
        image_processor={
            "do_image_splitting": False,
            "size": {"longest_edge": size},
            "max_image_size": {"longest_edge": size},
        },
    )


def write_smolvlm(
    directory: str | Path,
    tokenizer,
    *,
    text: dict,
    vision: dict,
    scale_factor: int,
    image_seq_len: int,
    image_processor: dict,
) -> Path:
    """A SmolVLM config (a Llama `text` config, a SigLIP `vision` config) and its processor (`tokenizer`,
    whose `<image>` token the config names), written to `directory`: the miniature's and the full-size
    stand-in's (`standins.save_smolvlm`) one code path."""
    from transformers import SmolVLMConfig, SmolVLMImageProcessor, SmolVLMProcessor, SmolVLMVideoProcessor

    directory = Path(directory)
    config = SmolVLMConfig(
        text_config={"model_type": "llama", **text},
        vision_config=vision,
        scale_factor=scale_factor,
        image_token_id=tokenizer.convert_tokens_to_ids(SMOLVLM_SPECIAL["image_token"]),
    )
    config.save_pretrained(directory)
    processor = SmolVLMProcessor(
        image_processor=SmolVLMImageProcessor(**image_processor),
        tokenizer=tokenizer,
        video_processor=SmolVLMVideoProcessor(),
        image_seq_len=image_seq_len,
    )
    processor.save_pretrained(directory)
    return directory
