"""Command-line flags made from a settings dataclass: one `--field-name` per field, with the field's own
default, type and docstring, so a default is stated once (in the dataclass) and the CLI cannot drift from it.

    add_options(parser, ConvertOptions, parsers={"cameras": parse_cameras})
    options = ConvertOptions(**given_options(args, ConvertOptions))

Flags the user did not give are left out of the namespace (`argparse.SUPPRESS`), so the dataclass applies
its default and its own checks. Booleans become switches: `--name` for a field that defaults to False,
`--no-name` for one that defaults to True.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import types
import typing
from collections.abc import Callable
from pathlib import Path

from draccus.wrappers.docstring import get_attribute_docstring

SCALARS = (int, float, str, Path)


def add_options(
    parser: argparse.ArgumentParser,
    settings: type,
    *,
    skip: tuple[str, ...] = (),
    parsers: dict[str, Callable[[str], object]] | None = None,
    positional: tuple[str, ...] = (),
    helps: dict[str, str] | None = None,
    flags: dict[str, str] | None = None,
) -> None:
    """Add a flag for every field of the dataclass `settings` but those in `skip`. `parsers`: field -> how to
    read its text (for dicts, lists and tuples); `positional`: fields given as positional arguments (lists
    take one or more); `helps`: field -> help where the docstring says too much or nothing; `flags`: field
    -> its flag where the derived one is not the established name."""
    parsers, helps, flags = parsers or {}, helps or {}, flags or {}
    hints = typing.get_type_hints(settings)
    for field in dataclasses.fields(settings):
        if field.name in skip:
            continue
        kind, optional = _unwrap(hints[field.name])
        default = _default(field)
        text = helps.get(field.name) or _docstring(settings, field.name)
        if field.name in positional:
            nargs = "+" if typing.get_origin(kind) is list else None
            parser.add_argument(field.name, nargs=nargs, help=text)
            continue
        flag = "--" + field.name.replace("_", "-")
        common = {"dest": field.name, "default": argparse.SUPPRESS}
        if kind is bool and field.name not in parsers:
            if default is True:
                flag = "--no-" + field.name.replace("_", "-")
            flag = flags.get(field.name, flag)
            parser.add_argument(flag, action="store_const", const=not default, help=text, **common)
            continue
        flag = flags.get(field.name, flag)
        read = parsers.get(field.name) or _reader(kind, settings, field.name)
        if default is dataclasses.MISSING:
            text = text or ""
            parser.add_argument(flag, type=read, required=True, help=text, **common)
            continue
        shown = "none" if default is None and optional else _shown(default)
        parser.add_argument(flag, type=read, help=f"{text} (default: {shown})".strip(), **common)


def given_options(args: argparse.Namespace, settings: type, skip: tuple[str, ...] = ()) -> dict:
    """The fields of `settings` the user gave (positional ones always), as keyword arguments."""
    names = {f.name for f in dataclasses.fields(settings)} - set(skip)
    return {name: value for name, value in vars(args).items() if name in names}


def comma_list(text: str) -> list[str]:
    """`a,b , c` -> ["a", "b", "c"]."""
    return [item.strip() for item in text.split(",") if item.strip()]


def parse_key_values(text: str) -> dict:
    """`a=1,b=DDPM,c=[1, 2]` -> {"a": 1, "b": "DDPM", "c": [1, 2]}: each value read as JSON, else kept as
    text; a comma starts the next pair only where `name=` follows it, so JSON lists keep theirs."""
    pairs = {}
    for item in re.split(r",(?=\s*[A-Za-z_]\w*=)", text):
        if not item.strip():
            continue
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise argparse.ArgumentTypeError(f"{item!r} is not name=value")
        try:
            pairs[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            pairs[key.strip()] = value.strip()
    return pairs


def flag_value(value) -> str:
    """A value as a flag's text: strings as they are, anything else as JSON (`true`, `null`, `[64, 128]`),
    which both draccus (`--policy.<field>=`) and `parse_key_values` read back."""
    return value if isinstance(value, str) else json.dumps(value)


def format_key_values(pairs: dict) -> str:
    """The text `parse_key_values` reads back as `pairs`."""
    return ",".join(f"{k}={flag_value(v)}" for k, v in pairs.items())


def _unwrap(kind) -> tuple[object, bool]:
    """(the type inside `X | None`, whether None is allowed)."""
    if isinstance(kind, types.UnionType) or typing.get_origin(kind) is typing.Union:
        inner = [a for a in typing.get_args(kind) if a is not type(None)]
        if len(inner) == 1:
            return inner[0], True
    return kind, False


def _reader(kind, settings: type, name: str) -> Callable[[str], object]:
    if kind in SCALARS:
        return kind
    if typing.get_origin(kind) is list and typing.get_args(kind) == (str,):
        return comma_list
    raise TypeError(f"{settings.__name__}.{name}: give a parser for its type {kind} (add_options(parsers=))")


def _default(field: dataclasses.Field):
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return dataclasses.MISSING


def _shown(value) -> str:
    if isinstance(value, dict):
        return ",".join(f"{k}={'none' if v is None else v}" for k, v in value.items()) or "none"
    if isinstance(value, list | tuple):
        return ",".join(str(v) for v in value) or "none"
    return str(value)


def _docstring(settings: type, name: str) -> str:
    """The field's docstring (the string under it), on one line; argparse's `%` escaped."""
    for cls in settings.__mro__:
        if dataclasses.is_dataclass(cls) and name in cls.__dataclass_fields__:
            doc = get_attribute_docstring(cls, name)
            text = doc.docstring_below or doc.comment_inline or doc.comment_above or ""
            if text:
                return " ".join(text.split()).replace("%", "%%")
    return ""
