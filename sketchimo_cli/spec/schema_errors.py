"""The wording of JSON Schema errors in every loader (specs, manifests, profiles): one plain
line `path: what is wrong (what is allowed)`, with the line it is on."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..errors import SpecError
from . import schema_fast
from .yaml_lines import join_path, line_of, path_text

if TYPE_CHECKING:  # imported only to word a problem (schema_fast.Validator)
    import jsonschema

# Bare words that only work as a mapping key, and how to write them.
_NEEDS_MAPPING = {
    "joint_path": "{joint_path: JointName}",
    "local": "{local: JointName}",
    "dynamic": "{dynamic: alpha}",
    "retime": "{retime: {weight: w}}",
    "smooth": "{smooth: {weight: w}}",
    "exaggerate": "{exaggerate: {weight: w}}",
    "average": "{average: [A, B]}",
    "relational": "{relational: [A, B]}",
}
# The mapping forms a string-or-mapping field also accepts, for "unknown value" messages.
_OTHER_FORMS = {
    "space": "{local: JointName}, {dynamic: alpha}",
    "target": "{joint_path: JointName}",
    "range": "[first, last]",
    "brush": "{line: {level: h}}, {retime: {...}}, {linearize: {...}}, {smooth: {...}}, "
             "{exaggerate: {...}}",
}
_TYPE_NAMES = {"object": "a mapping", "array": "a list", "string": "a string",
               "integer": "an integer", "number": "a number", "boolean": "true or false",
               "null": "null"}


# --------------------------------------------------------------------------- public API

def _resolve(schema: dict) -> dict:
    """A subschema with its local "$ref" followed (its own keys win), for titles and bounds."""
    ref = schema.get("$ref", "")
    if not ref.startswith("#/$defs/"):
        return schema
    from .schema import spec_schema

    base = _resolve(spec_schema()["$defs"][ref[len("#/$defs/"):]])
    return {**base, **{k: v for k, v in schema.items() if k != "$ref"}}


def _plural(noun: str, n: int) -> str:
    if n == 1:
        return noun
    if noun.endswith("y") and noun[-2:-1] not in "aeiou":
        return noun[:-1] + "ies"
    return noun + "s"


def _item_noun(schema: dict) -> str:
    items = schema.get("items")
    title = _resolve(items).get("title") if isinstance(items, dict) else None
    return title.lower() if title else "item"


def number_text(value) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return f"{value:g}" if value.is_integer() else repr(value)
    text = str(value)
    return text if len(text) <= 20 else f"{text[:6]}...({len(text)} digits)"


def _describe_value(value) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return f"the integer {number_text(value)}"
    if isinstance(value, float):
        return f"the number {number_text(value)}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"the string '{shown}'"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return f"a {type(value).__name__} ({value})"


def suggest(word: str, options) -> str | None:
    options = [str(o) for o in options]
    folded = [o for o in options if o.lower() == str(word).lower()]
    if folded:
        return folded[0]
    import difflib  # only a misspelt name needs it: not loaded by every editor process

    close = difflib.get_close_matches(str(word), options, n=1, cutoff=0.6)
    return close[0] if close else None


def quoted(words) -> str:
    return ", ".join(f"'{w}'" for w in words)


def _and(words) -> str:
    q = [f"'{w}'" for w in words]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " and " + q[-1]


def _bounds(schema: dict) -> str:
    parts = []
    for key, op in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="),
                    ("exclusiveMaximum", "<")):
        if key in schema:
            parts.append(f"{op} {number_text(schema[key])}")
    return " and ".join(parts)


def _form_hint(schema: dict) -> str:
    title = str(schema.get("title", ""))
    return f" for a {title.lower()}" if title.endswith("camera") else ""


def explain(error: jsonschema.ValidationError) -> tuple[str, str]:
    """(YAML path to report at, plain-English message) for one jsonschema error."""
    path = ""
    for part in error.absolute_path:
        path = join_path(path, part)
    kind, schema, value = error.validator, _resolve(error.schema), error.instance

    if kind == "additionalProperties" and isinstance(value, dict):
        allowed = list(schema.get("properties", {}))
        extra = next((k for k in value if k not in allowed), None)
        if extra is None:
            return path, error.message
        guess = suggest(extra, allowed)
        hint = f"did you mean '{guess}'?" if guess else f"allowed keys: {quoted(allowed)}"
        return join_path(path, extra), f"unknown key '{extra}'{_form_hint(schema)} ({hint})"
    if kind == "required" and isinstance(value, dict):
        missing = [k for k in schema.get("required", []) if k not in value]
        noun = "key" if len(missing) == 1 else "keys"
        return path, f"missing required {noun} {_and(missing)}{_form_hint(schema)}"
    if kind == "type":
        types = error.validator_value
        types = [types] if isinstance(types, str) else list(types)
        expected = " or ".join(_TYPE_NAMES.get(t, t) for t in types)
        message = f"expected {expected}, got {_describe_value(value)}"
        if "string" in types and (value is None or isinstance(value, (bool, int, float))):
            message += " (quote it to use it as a name)"
        return path, message
    if kind in ("minItems", "maxItems") and isinstance(value, list):
        noun = _item_noun(schema)
        lo, hi = schema.get("minItems"), schema.get("maxItems")
        if lo is not None and lo == hi:
            return path, f"needs exactly {lo} {_plural(noun, lo)} (got {len(value)})"
        if kind == "minItems":
            return path, f"needs at least {lo} {_plural(noun, lo)}"
        return path, f"takes at most {hi} {_plural(noun, hi)} (got {len(value)})"
    if kind in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        return path, f"{number_text(value)} is out of range: must be {_bounds(schema)}"
    if kind == "const" and path == "sketchimo":
        from .model import SPEC_VERSION  # (model loads numpy: a manifest's check does not)

        shown = number_text(value) if isinstance(value, (int, float)) and not isinstance(
            value, bool) else _describe_value(value)
        return path, f"unsupported format version {shown}: this sketchimo reads version " \
            f"{SPEC_VERSION}"
    if kind in ("const", "enum"):
        allowed = [error.validator_value] if kind == "const" else list(error.validator_value)
        field = path.rsplit(".", 1)[-1]
        if isinstance(value, str) and value in _NEEDS_MAPPING:
            return path, f"'{value}' needs a value: write {_NEEDS_MAPPING[value]}"
        others = f", or {_OTHER_FORMS[field]}" if field in _OTHER_FORMS else ""
        shown = f"'{value}'" if isinstance(value, str) else _describe_value(value)
        message = f"unknown value {shown} (allowed: {quoted(allowed)}{others})"
        guess = suggest(value, allowed) if isinstance(value, str) else None
        return path, message + (f"; did you mean '{guess}'?" if guess else "")
    if kind == "minLength":
        if "propertyNames" in error.schema_path:
            return path, "a name must not be empty"
        return path, "must not be empty"
    if kind == "uniqueItems" and isinstance(value, list):
        twice = next((v for i, v in enumerate(value) if v in value[:i]), None)
        if twice is not None:
            return path, f"lists '{twice}' more than once"
    if kind in ("minProperties", "maxProperties") and isinstance(value, dict):
        allowed = list(schema.get("properties", {}))
        if schema.get("maxProperties") == 1:
            got = f" (got {_and(value)})" if value else ""
            return path, f"give exactly one of {quoted(allowed)}{got}"
        return path, f"must not be empty: give {' and/or '.join(repr(a) for a in allowed)}"
    return path, error.message


def raise_first_error(validator: schema_fast.Validator | jsonschema.Draft202012Validator, data,
                      lines: dict[str, int], root_line: int, source: str,
                      explain: Callable[[jsonschema.ValidationError], tuple[str, str]]) -> None:
    """Raise a SpecError for the first schema problem in file order, in plain words (the
    stroke-spec and batch-manifest loaders share this)."""
    errors = schema_errors(validator, data, lines, root_line, source, explain)
    if errors:
        raise errors[0]


def schema_errors(validator: schema_fast.Validator | jsonschema.Draft202012Validator, data,
                  lines: dict[str, int], root_line: int, source: str,
                  explain: Callable[[jsonschema.ValidationError], tuple[str, str]]
                  ) -> list[SpecError]:
    """Every schema problem as a SpecError, in file order, one per YAML path and message.
    A document schema_fast finds valid has none (jsonschema is not run); any other is
    walked by jsonschema, which finds and words its problems."""
    if schema_fast.valid(validator.schema, data):
        return []
    errors = list(validator.iter_errors(data))
    if not errors:
        return []
    # An unknown key next to a missing one is usually a typo of it: report the typo.
    typo_at = {tuple(e.absolute_path) for e in errors if e.validator == "additionalProperties"}
    kept = [e for e in errors
            if not (e.validator == "required" and tuple(e.absolute_path) in typo_at)]
    explained = list(dict.fromkeys(explain(e) for e in kept))
    # File order; ties keep jsonschema's (schema-keyword) order.
    order = sorted(range(len(explained)),
                   key=lambda i: line_of(lines, explained[i][0], root_line))
    return [SpecError(source, f"{path_text(path)}: {message}", line_of(lines, path, root_line))
            for path, message in (explained[i] for i in order)]


# --------------------------------------------------------------------------- typed spec
