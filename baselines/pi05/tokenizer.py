"""The prompt tokenizer: PaliGemma's from `policy.pretrained`, or one built here.

PaliGemma's tokenizer cannot be downloaded here (LeRobot's `PI0Policy.__init__` would fetch it).
`policy.pretrained=PATH` loads a real one from PATH (``tokenizer.json`` / ``tokenizer.model``,
through transformers, offline). Otherwise a word-level tokenizer is built from what the prompts
can hold: the numbers 0-255 (the discretised state), the words of every task description and of
the fixed prompts, and the prompt format's punctuation; any other word is ``[UNK]``. It is
saved into the checkpoint (its JSON), so a trained model reloads with the same ids.
"""

from __future__ import annotations

from pathlib import Path

SPECIALS = ["<pad>", "<eos>", "<bos>", "<unk>"]  # ids 0, 1, 2, 3: the Gemma configs' pad, eos and bos
FORMAT_WORDS = ["task", "state", "action", "complete", "the", ":", ";", ",", ".", "-", "'", "!"]


def build_word_tokenizer(texts: list[str]) -> str:
    """A word-level tokenizer (lower-cased, split on spaces and punctuation), as its JSON."""
    from tokenizers import Tokenizer, models, normalizers, pre_tokenizers

    pre = pre_tokenizers.Whitespace()
    words = {w for t in texts for w, _ in pre.pre_tokenize_str(t.lower())}
    vocab = [*SPECIALS, *map(str, range(256)), *sorted(set(FORMAT_WORDS) | words - set(map(str, range(256))))]
    tok = Tokenizer(models.WordLevel({w: i for i, w in enumerate(dict.fromkeys(vocab))}, unk_token="<unk>"))
    tok.normalizer = normalizers.Lowercase()
    tok.pre_tokenizer = pre
    return tok.to_str()


def load_tokenizer(json_text: str | None = None, pretrained: str | None = None):
    """A transformers tokenizer: from `pretrained` (a local folder), else from `json_text`."""
    from transformers import AutoTokenizer, PreTrainedTokenizerFast

    if pretrained and any((Path(pretrained) / n).is_file() for n in ("tokenizer.json", "tokenizer.model")):
        return AutoTokenizer.from_pretrained(pretrained, local_files_only=True)
    from tokenizers import Tokenizer

    return PreTrainedTokenizerFast(tokenizer_object=Tokenizer.from_str(json_text), pad_token="<pad>",
                                   eos_token="<eos>", bos_token="<bos>", unk_token="<unk>")


def tokenize(tokenizer, prompts: list[str], max_tokens: int):
    """(ids (B, L), mask (B, L)) with a leading bos, padded right to `max_tokens` (as openpi)."""
    enc = tokenizer([tokenizer.bos_token + " " + p if tokenizer.bos_token else p for p in prompts],
                    padding="max_length", truncation=True, max_length=max_tokens, return_tensors="pt")
    return enc["input_ids"], enc["attention_mask"].bool()
