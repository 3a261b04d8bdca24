"""Reading a case: TOML text -> dotted overrides -> validated, frozen ``Case``.

A case file is data: it is parsed as TOML and validated, never evaluated.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Iterable

import tomli_w
from pydantic import ValidationError

from .schema import Case


class CaseError(ValueError):
    """A case that cannot run; ``messages`` name the field, the value and what is allowed."""

    def __init__(self, source: str, messages: list[str]):
        self.source = source
        self.messages = messages
        super().__init__(f"{source}: " + "; ".join(messages))


def parse_override(text: str) -> tuple[list[str], Any]:
    """``a.b.c=VALUE`` -> (["a", "b", "c"], value); VALUE is a TOML literal, else a bare string."""
    if "=" not in text:
        raise CaseError("--set", [f"'{text}' is not of the form dotted.key=value"])
    key, raw = text.split("=", 1)
    path = [part.strip() for part in key.strip().split(".")]
    if not all(path):
        raise CaseError("--set", [f"'{key}' is not a dotted key such as time.end"])
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word such as eulerian, or a path such as runs/r1
    return path, value


def apply_overrides(data: dict, overrides: Iterable[str]) -> dict:
    for text in overrides:
        path, value = parse_override(text)
        node = data
        for part in path[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise CaseError("--set", [f"'{'.'.join(path)}': '{part}' is a value, not a section"])
            node = child
        node[path[-1]] = value
    return data


def _format_errors(error: ValidationError, data: dict) -> list[str]:
    messages = []
    for item in error.errors():
        where = ".".join(_field_path(item["loc"], data))
        message = item["msg"].removeprefix("Value error, ")
        if item["type"] == "extra_forbidden":
            message = "unknown key (not part of the schema; check the spelling)"
        elif item["type"] == "missing":
            message = "required but missing"
        value = item.get("input")
        shown = "" if item["type"] == "missing" or isinstance(value, dict) else f" (got {value!r})"
        messages.append(f"{where}: {message}{shown}" if where else f"{message}{shown}")
    return messages


def _field_path(loc: tuple, data) -> list[str]:
    """The user's dotted path: pydantic inserts the tag of a discriminated union member
    (e.g. 'tait') into the location; it is not a key of the case, so it is dropped."""
    path = []
    node = data
    for part in loc:
        if isinstance(node, dict) and part not in node and part in node.values():
            continue
        path.append(str(part))
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        else:
            node = None
    return path


def case_from_dict(data: dict, source: str = "<case>") -> Case:
    try:
        return Case.model_validate(data)
    except ValidationError as error:
        raise CaseError(source, _format_errors(error, data)) from None


def load_case(path: str | Path, overrides: Iterable[str] = ()) -> Case:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise CaseError(str(path), [f"cannot read the case file: {error.strerror}"]) from None
    return case_from_toml(text, overrides, source=str(path))


def case_from_toml(text: str, overrides: Iterable[str] = (), source: str = "<case>") -> Case:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise CaseError(source, [f"not valid TOML: {error}"]) from None
    return case_from_dict(apply_overrides(data, overrides), source)


def case_to_toml(case: Case) -> str:
    """The resolved case (defaults filled in) as TOML text; loading it gives the same case."""
    return tomli_w.dumps(case.model_dump(mode="json", exclude_none=True))
