"""Generate the case-file reference (Markdown) from the schema in ``schema.py``.

Everything about keys -- names, types, ranges, choices, defaults, descriptions, the members of a
tagged union and their docstrings -- is read from the pydantic models, so a field or union
member added to the schema appears here without touching this module. Only the introduction
(how a case is read) is prose.

    python -m sphale_cli.case.docgen > docs/case-reference.md     # what ``make docs`` runs
"""
from __future__ import annotations

import inspect
import json
import math
import re
import sys
import types
import typing
from typing import Any, Annotated, Literal, Union

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined, to_jsonable_python

from .schema import Case

_MAX_HEADING = 6
_NONE = type(None)


# --- reading annotations ---------------------------------------------------------------
def _unwrap(tp: Any) -> tuple[Any, list[Any]]:
    """Strip ``Annotated`` layers; return the bare type and its constraint objects."""
    metadata: list[Any] = []
    while typing.get_origin(tp) is Annotated:
        tp, *extra = typing.get_args(tp)
        metadata.extend(extra)
    return tp, _flatten(metadata)


def _flatten(metadata: list[Any]) -> list[Any]:
    flat: list[Any] = []
    for item in metadata:
        if isinstance(item, FieldInfo):
            flat.extend(_flatten(list(item.metadata)))
        else:
            flat.append(item)
    return flat


def _is_union(tp: Any) -> bool:
    return typing.get_origin(tp) in (Union, types.UnionType)


def _options(tp: Any) -> list[Any]:
    """The non-None alternatives of a (possibly optional) type."""
    tp, _ = _unwrap(tp)
    if _is_union(tp):
        return [arg for arg in typing.get_args(tp) if _unwrap(arg)[0] is not _NONE]
    return [tp]


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _table_models(tp: Any) -> list[type[BaseModel]] | None:
    """The model classes when the value is a table (one model or a union of models), else None."""
    options = [_unwrap(opt)[0] for opt in _options(tp)]
    if options and all(_is_model(opt) for opt in options):
        return options
    return None


def _array_models(tp: Any) -> list[type[BaseModel]] | None:
    """The model classes when the value is an array of tables (``list[Model]``), else None."""
    options = [_unwrap(opt)[0] for opt in _options(tp)]
    if len(options) == 1 and typing.get_origin(options[0]) in (list, tuple, set, frozenset):
        args = [a for a in typing.get_args(options[0]) if a is not Ellipsis]
        if len(args) == 1:
            return _table_models(args[0])
    return None


def _discriminator(field: FieldInfo) -> str | None:
    disc = field.discriminator
    if isinstance(disc, str):
        return disc
    disc = getattr(disc, "discriminator", None)  # pydantic.Discriminator with a field name
    return disc if isinstance(disc, str) else None


def _tag(model: type[BaseModel], disc: str | None) -> Any:
    """The discriminator value(s) that select ``model`` (a Literal on the tag field)."""
    if disc is None or disc not in model.model_fields:
        return None
    tp, _ = _unwrap(model.model_fields[disc].annotation)
    if typing.get_origin(tp) is Literal:
        values = typing.get_args(tp)
        return values[0] if len(values) == 1 else list(values)
    return None


# --- rendering values and types ----------------------------------------------------------
def _toml(value: Any) -> str:
    """A JSON-able value as an inline TOML literal."""
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        if not value:
            return "{}"
        return "{ " + ", ".join(f"{_key(k)} = {_toml(v)}" for k, v in value.items()) + " }"
    return json.dumps(to_jsonable_python(value), ensure_ascii=False)


def _key(name: str) -> str:
    plain = name and all(c.isalnum() or c in "_-" for c in name) and name.isascii()
    return name if plain else json.dumps(name)


def _number(value: Any) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return format(value, "g") if isinstance(value, float) else str(value)


def _constraint_text(base: str, constraints: list[Any]) -> str:
    found: dict[str, Any] = {}
    for item in constraints:
        for attr in ("gt", "ge", "lt", "le", "multiple_of", "min_length", "max_length", "pattern"):
            value = getattr(item, attr, None)
            if value is not None and attr not in found:
                found[attr] = value
    lower = ("gt", found["gt"]) if "gt" in found else ("ge", found["ge"]) if "ge" in found else None
    upper = ("lt", found["lt"]) if "lt" in found else ("le", found["le"]) if "le" in found else None
    text = base
    if lower and upper:
        text += (f" in {'(' if lower[0] == 'gt' else '['}{_number(lower[1])}, "
                 f"{_number(upper[1])}{')' if upper[0] == 'lt' else ']'}")
    elif lower:
        text += f" {'>' if lower[0] == 'gt' else '>='} {_number(lower[1])}"
    elif upper:
        text += f" {'<' if upper[0] == 'lt' else '<='} {_number(upper[1])}"
    if "multiple_of" in found:
        text += f", multiple of {_number(found['multiple_of'])}"
    lo_len, hi_len = found.get("min_length"), found.get("max_length")
    if lo_len is not None and lo_len == hi_len:
        text += f", length {lo_len}"
    else:
        if lo_len is not None:
            text += f", length >= {lo_len}"
        if hi_len is not None:
            text += f", length <= {hi_len}"
    if "pattern" in found:
        text += f" matching {found['pattern']}"
    return text


def _type_text(tp: Any) -> str:
    tp, constraints = _unwrap(tp)
    if _is_union(tp):
        options = [arg for arg in typing.get_args(tp) if _unwrap(arg)[0] is not _NONE]
        if _table_models(tp):
            text = "table"
        else:
            text = " | ".join(_type_text(arg) for arg in options)
        return _constraint_text(text, constraints)
    origin = typing.get_origin(tp)
    if origin is Literal:
        text = " | ".join(_toml(to_jsonable_python(v)) for v in typing.get_args(tp))
    elif origin in (list, set, frozenset):
        args = typing.get_args(tp)
        text = f"list[{_type_text(args[0])}]" if args else "list"
    elif origin is tuple:
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if not args:
            text = "list"
        elif len(args) == 1 or Ellipsis in typing.get_args(tp):
            text = f"list[{_type_text(args[0])}]"
        else:
            text = "[" + ", ".join(_type_text(a) for a in args) + "]"
    elif origin is dict:
        args = typing.get_args(tp)
        text = f"table of {_type_text(args[1])}" if len(args) == 2 else "table"
    elif _is_model(tp):
        text = "table"
    elif tp is Any:
        text = "any"
    elif isinstance(tp, type):
        text = tp.__name__
    else:
        text = str(tp).replace("typing.", "")
    return _constraint_text(text, constraints)


def _field_type_text(field: FieldInfo) -> str:
    # pydantic moves the constraints of a field's outer Annotated / Field(...) into .metadata
    tp = Annotated[(field.annotation, *field.metadata)] if field.metadata else field.annotation
    return _type_text(tp)


def _default_of(field: FieldInfo) -> Any:
    if field.default is not PydanticUndefined:
        return field.default
    return field.get_default(call_default_factory=True)


def _default_text(field: FieldInfo) -> str:
    if field.is_required():
        return "required"
    try:
        value = _default_of(field)
    except Exception:  # a factory that needs the validated data
        return "computed"
    if value is None:
        return "unset"
    if isinstance(value, BaseModel):
        return _model_default_text(value)
    return _code(_toml(to_jsonable_python(value)))


def _model_default_text(value: BaseModel) -> str:
    """'all keys default' when the default is the model with every default, else the table."""
    try:
        if type(value)() == value:
            return "every key at its default"
    except Exception:
        pass
    return _code(_toml(value.model_dump(mode="json", exclude_none=True)))


# --- Markdown helpers --------------------------------------------------------------------
def _code(text: str) -> str:
    fence = "``" if "`" in text else "`"
    pad = " " if fence == "``" else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def _cell(text: str) -> str:
    """Text safe inside a table cell (pipes escaped, also inside code spans, per GFM)."""
    return text.replace("\n", " ").replace("|", "\\|")


def _prose(text: str) -> str:
    """Free text from the schema, with the few characters Markdown would swallow escaped."""
    for char in ("\\", "`", "*"):
        text = text.replace(char, "\\" + char)
    return re.sub(r"<(?=[A-Za-z/!?])", r"\\<", text)  # <name> would be read as an HTML tag


def _docstring(model: type[BaseModel]) -> str:
    doc = model.__dict__.get("__doc__")  # own docstring only, never BaseModel's
    return inspect.cleandoc(doc) if doc else ""


def _table_name(path: str) -> str:
    """How the table at ``path`` is written in TOML: [a.b], or [[a.b]] for an array of tables."""
    return f"[[{path[:-2]}]]" if path.endswith("[]") else f"[{path}]"


def _heading(level: int, text: str) -> str:
    return "#" * min(level, _MAX_HEADING) + " " + text


# --- rendering the schema ----------------------------------------------------------------
class _Writer:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def para(self, *lines: str) -> None:
        if self.lines and self.lines[-1] != "":
            self.lines.append("")
        self.lines.extend(lines)
        self.lines.append("")

    def text(self) -> str:
        while self.lines and self.lines[-1] == "":
            self.lines.pop()
        return "\n".join(self.lines) + "\n"


def _row_description(field: FieldInfo, path: str, tag_field: bool) -> str:
    parts = []
    if tag_field:
        parts.append("Selects this variant.")
    if field.description:
        parts.append(_prose(field.description))
    nested = _table_models(field.annotation) or _array_models(field.annotation)
    if nested and not field.description:
        target = f"{path}[]" if _array_models(field.annotation) else path
        parts.append(f"Keys listed under {_code(_table_name(target))} below.")
    return " ".join(parts)


def _render_fields(out: _Writer, fields: dict[str, FieldInfo], path: str, level: int,
                   tag_field: str | None = None) -> None:
    """The key table of one model's fields, then one sub-section per nested table."""
    rows, nested = [], []
    for name, field in fields.items():
        key = field.alias or name
        dotted = f"{path}.{key}" if path else key
        array = _array_models(field.annotation)
        kind = "array of tables" if array else _field_type_text(field)
        rows.append((dotted, kind, _default_text(field), _row_description(field, dotted, key == tag_field)))
        if array:
            nested.append((f"{dotted}[]", field, array))
        elif (models := _table_models(field.annotation)) is not None:
            nested.append((dotted, field, models))
    if rows:
        out.para("| Key | Type | Default | Description |",
                 "| --- | --- | --- | --- |",
                 *(f"| {_cell(_code(k))} | {_cell(_code(t))} | {_cell(d)} | {_cell(s)} |"
                   for k, t, d, s in rows))
    else:
        out.para("No keys.")
    for dotted, field, models in nested:
        _render_table(out, dotted, field, models, level + 1)


def _render_table(out: _Writer, path: str, field: FieldInfo, models: list[type[BaseModel]],
                  level: int) -> None:
    """A table-valued key: a plain table, or a union with one sub-section per member."""
    out.para(_heading(level, _code(_table_name(path))))
    if field.description:
        out.para(_prose(field.description))
    if path.endswith("[]"):
        out.para(f"Array of tables: one {_code(_table_name(path))} table per entry, each with the keys below.")
    if field.is_required():
        out.para("**Required.**")
    else:
        out.para(f"**Optional**; if omitted: {_default_text(field)}.")
    disc = _discriminator(field)
    if len(models) == 1 and disc is None:
        if doc := _docstring(models[0]):
            out.para(_prose(doc))
        _render_fields(out, models[0].model_fields, path, level)
        return
    if disc is not None:
        tags = [_tag(m, disc) for m in models]
        choices = ", ".join(_code(_toml(t)) for t in tags)
        if len(models) == 1:
            out.para(f"Variant selected by {_code(f'{path}.{disc}')}: {choices} (currently the only one).")
        else:
            out.para(f"One of {len(models)} variants, selected by {_code(f'{path}.{disc}')}: {choices}.")
    else:
        out.para(f"One of {len(models)} alternatives, told apart by their keys.")
    for model in models:
        tag = _tag(model, disc)
        title = _code(f"{disc} = {_toml(tag)}") if tag is not None else _code(model.__name__)
        out.para(_heading(level + 1, title))
        if doc := _docstring(model):
            out.para(_prose(doc))
        _render_fields(out, model.model_fields, path, level + 1, tag_field=disc)


def _intro(out: _Writer, root: type[BaseModel]) -> None:
    sections = [(n, f) for n, f in root.model_fields.items()
                if _table_models(f.annotation) or _array_models(f.annotation)]
    required = [n for n, f in sections if f.is_required()]
    optional = [n for n, f in sections if not f.is_required()]
    selectors = [f"{_code(f'[{n}]')} by {_code(f'{n}.{_discriminator(f)}')}"
                 for n, f in sections if _discriminator(f)]
    out.para("# Case file reference")
    out.para("<!-- Generated from sphale_cli/case/schema.py by `python -m sphale_cli.case.docgen`. "
             "Do not edit by hand: run `make docs`. -->")
    out.para("A case file is a TOML document describing one run (`sphale run CASE.toml`). It is read "
             "as data and validated against the schema below, never evaluated. Each section is a TOML "
             "table (`[eos]`); a nested table may also be written inline, e.g. "
             "`left = { density = 1100.0, velocity = [0.0] }`.")
    out.para(
        "- Required sections: " + ", ".join(_code(f"[{n}]") for n in required) + "."
        + (" Optional (defaults apply when omitted): " + ", ".join(_code(f"[{n}]") for n in optional) + "."
           if optional else ""),
        "- A key whose default is *required* must be given; *unset* means the key may be omitted "
        "(TOML has no null).",
        "- Unknown keys are errors, not warnings: a typo such as `eos.gama` stops the load and names "
        "the key's dotted path.",
        *(["- Sections with variants are selected by a tag key: " + ", ".join(selectors)
           + ". Each variant accepts only its own keys."] if selectors else []),
        "- Types: `float > 0` is a number with that range (an integer is accepted for a float), "
        "`\"a\" | \"b\"` is one of these literal values, `list[float]` is a TOML array, `table` a "
        "TOML table.",
    )
    out.para("**Overrides.** `--set dotted.key=value` (repeatable) changes a key after the file is "
             "read and before it is validated, e.g. `--set time.end=2e-5 --set initial.left.velocity=[60.0]`. "
             "The value is a TOML literal (`2e-5`, `true`, `[60.0]`, `\"text\"`, `{ kind = \"none\" }`); "
             "text that is not a TOML literal is taken as a bare string, so `--set frame.kind=eulerian` "
             "and `--set output.directory=runs/x` need no quotes. Missing tables on the path are created.")
    out.para("**Errors.** Invalid input -- an unreadable file, invalid TOML, a missing or unknown key, "
             "a value of the wrong type or outside its range, an inconsistent combination, a malformed "
             "`--set` -- is reported with the field path, the offending value and what is allowed, and "
             "the command exits with status 2.")


def render_reference(root: type[BaseModel] = Case) -> str:
    """The case-file reference as Markdown, generated from ``root`` (the ``Case`` model)."""
    out = _Writer()
    _intro(out, root)
    scalars = [(n, f) for n, f in root.model_fields.items()
               if not (_table_models(f.annotation) or _array_models(f.annotation))]
    if scalars:  # top-level keys outside any table, should the schema ever grow some
        out.para(_heading(2, "Top-level keys"))
        _render_fields(out, dict(scalars), "", 2)
    for name, field in root.model_fields.items():
        models = _table_models(field.annotation)
        array = _array_models(field.annotation)
        if array:
            _render_table(out, f"{field.alias or name}[]", field, array, 2)
        elif models:
            _render_table(out, field.alias or name, field, models, 2)
    return out.text()


def main() -> None:
    sys.stdout.write(render_reference())


if __name__ == "__main__":
    main()
