"""A fast yes to "is this document valid under this JSON Schema?", without jsonschema.

The loaders (specs, batch manifests, joint profiles) check a document here first: `valid`
answers True only when the document certainly meets the schema (draft 2020-12, the keywords
our schemas use, read as jsonschema 4 reads them); anything else (a problem, or a keyword,
a reference or a value type this module does not read) answers False and the loader runs
jsonschema itself, which finds and words the problem as before. So a valid document never
pays jsonschema's import (50-80 ms) nor its walk, and every error message, its YAML path and
its line stay jsonschema's.

Inside, each check is three-valued (True: valid, False: certainly invalid, None: not
sure), because `not`, `if`, `anyOf` and `oneOf` turn a sub-verdict around: a "not sure"
anywhere under them makes the whole answer "not sure", never a guess.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

__all__ = ["Validator", "valid"]

_ANNOTATIONS = frozenset({"title", "description", "default", "examples", "$comment",
                          "$schema", "readOnly", "writeOnly", "deprecated", "$defs"})
_SCALARS = (str, int, float, bool, type(None))


def valid(schema: dict | bool, instance) -> bool:
    """True when `instance` certainly meets `schema` (a whole schema document: its local
    `$ref`s are read against it); False when it does not or this module cannot tell."""
    return _Checker(schema).check(schema, instance) is True


class Validator:
    """A schema's validator for the loaders: `schema`, read by `valid`, and `iter_errors`,
    jsonschema's Draft202012Validator made (and jsonschema imported) on first use."""

    def __init__(self, schema: dict):
        self.schema = schema
        self._jsonschema = None

    def iter_errors(self, instance):
        if self._jsonschema is None:
            import jsonschema

            self._jsonschema = jsonschema.Draft202012Validator(self.schema)
        return self._jsonschema.iter_errors(instance)


class _Checker:
    def __init__(self, root):
        self.root = root

    def check(self, schema, inst) -> bool | None:
        if schema is True:
            return True
        if schema is False:
            return False
        if not isinstance(schema, dict):
            return None
        if not _plain(inst):
            return None
        verdict: bool | None = True
        for key, value in schema.items():
            rule = _RULES.get(key)
            if rule is None:
                if key in _ANNOTATIONS or (key == "$id" and schema is self.root):
                    continue
                if key in ("then", "else") and "if" in schema:
                    continue  # read with "if"
                return None  # a keyword not read here
            result = rule(self, value, inst, schema)
            if result is False:
                return False
            if result is None:
                verdict = None
        return verdict

    def resolve(self, ref: str):
        if not isinstance(ref, str) or not ref.startswith("#"):
            return _UNKNOWN
        node = self.root
        if ref == "#":
            return node
        if not ref.startswith("#/"):
            return _UNKNOWN
        for part in ref[2:].split("/"):
            part = part.replace("~1", "/").replace("~0", "~")
            if "%" in part:
                return _UNKNOWN
            if isinstance(node, dict) and part in node:
                node = node[part]
            elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
                node = node[int(part)]
            else:
                return _UNKNOWN
        return node


_UNKNOWN = object()


def _plain(inst) -> bool:
    """Whether a value is of the types a YAML or JSON reader gives, which this module reads
    exactly as jsonschema does (anything else: not sure)."""
    if isinstance(inst, dict):
        return all(type(k) is str for k in inst)
    return type(inst) is list or type(inst) in _SCALARS


# --------------------------------------------------------------------------- jsonschema's reading

def _is_type(inst, name: str) -> bool | None:
    if name == "object":
        return isinstance(inst, dict)
    if name == "array":
        return isinstance(inst, list)
    if name == "string":
        return isinstance(inst, str)
    if name == "boolean":
        return isinstance(inst, bool)
    if name == "null":
        return inst is None
    if name == "number":
        return isinstance(inst, (int, float)) and not isinstance(inst, bool)
    if name == "integer":
        if isinstance(inst, bool):
            return False
        return isinstance(inst, int) or (isinstance(inst, float) and inst.is_integer())
    return None


def _number(inst) -> bool:
    return isinstance(inst, (int, float)) and not isinstance(inst, bool)


def _equal(one, two) -> bool:
    """jsonschema's `equal`: True and 1 differ, lists and mappings compared item by item."""
    if one is two:
        return True
    if isinstance(one, str) or isinstance(two, str):
        return one == two
    if isinstance(one, Sequence) and isinstance(two, Sequence):
        return len(one) == len(two) and all(_equal(a, b) for a, b in zip(one, two))
    if isinstance(one, Mapping) and isinstance(two, Mapping):
        return len(one) == len(two) and all(k in two and _equal(v, two[k])
                                            for k, v in one.items())
    return _unbool(one) == _unbool(two)


_TRUE, _FALSE = object(), object()


def _unbool(element):
    if element is True:
        return _TRUE
    if element is False:
        return _FALSE
    return element


def _unique(items: list) -> bool:
    """jsonschema's `uniq`."""
    try:
        ordered = sorted(_unbool(i) for i in items)
        return not any(_equal(a, b) for a, b in zip(ordered, ordered[1:]))
    except (NotImplementedError, TypeError):
        seen: list = []
        for e in items:
            e = _unbool(e)
            if any(_equal(i, e) for i in seen):
                return False
            seen.append(e)
        return True


# --------------------------------------------------------------------------- the keywords

def _type(c, types, inst, schema):
    names = [types] if isinstance(types, str) else types
    if not isinstance(names, list):
        return None
    results = [_is_type(inst, name) for name in names]
    if any(r is True for r in results):
        return True
    return None if any(r is None for r in results) else False


def _const(c, value, inst, schema):
    return _equal(inst, value)


def _enum(c, values, inst, schema):
    if not isinstance(values, list):
        return None
    return any(_equal(v, inst) for v in values)


def _properties(c, props, inst, schema):
    if not isinstance(inst, dict):
        return True
    return _each(c, ((props[k], inst[k]) for k in props if k in inst))


def _each(c, pairs) -> bool | None:
    verdict: bool | None = True
    for sub, value in pairs:
        result = c.check(sub, value)
        if result is False:
            return False
        if result is None:
            verdict = None
    return verdict


def _pattern_properties(c, patterns, inst, schema):
    if not isinstance(inst, dict):
        return True
    return _each(c, ((sub, v) for pattern, sub in patterns.items() for k, v in inst.items()
                     if re.search(pattern, k)))


def _additional_properties(c, extra, inst, schema):
    if not isinstance(inst, dict):
        return True
    props = schema.get("properties", {})
    patterns = "|".join(schema.get("patternProperties", {}))
    extras = [k for k in inst if k not in props and not (patterns and re.search(patterns, k))]
    if isinstance(extra, dict):
        return _each(c, ((extra, inst[k]) for k in extras))
    if extra is True or extra is False:
        return extra or not extras
    return None


def _property_names(c, names, inst, schema):
    if not isinstance(inst, dict):
        return True
    return _each(c, ((names, k) for k in inst))


def _required(c, names, inst, schema):
    if not isinstance(inst, dict):
        return True
    return all(name in inst for name in names)


def _dependent_required(c, deps, inst, schema):
    if not isinstance(inst, dict):
        return True
    return all(each in inst for prop, needed in deps.items() if prop in inst
               for each in needed)


def _min_properties(c, n, inst, schema):
    return not (isinstance(inst, dict) and len(inst) < n)


def _max_properties(c, n, inst, schema):
    return not (isinstance(inst, dict) and len(inst) > n)


def _items(c, items, inst, schema):
    if not isinstance(inst, list):
        return True
    rest = inst[len(schema.get("prefixItems", [])):]
    if not rest:
        return True
    if items is False:
        return False
    return _each(c, ((items, v) for v in rest))


def _prefix_items(c, subs, inst, schema):
    if not isinstance(inst, list):
        return True
    return _each(c, zip(subs, inst))


def _min_items(c, n, inst, schema):
    return not (isinstance(inst, list) and len(inst) < n)


def _max_items(c, n, inst, schema):
    return not (isinstance(inst, list) and len(inst) > n)


def _unique_items(c, flag, inst, schema):
    return not (flag and isinstance(inst, list) and not _unique(inst))


def _min_length(c, n, inst, schema):
    return not (isinstance(inst, str) and len(inst) < n)


def _max_length(c, n, inst, schema):
    return not (isinstance(inst, str) and len(inst) > n)


def _pattern(c, pattern, inst, schema):
    return not (isinstance(inst, str) and not re.search(pattern, inst))


def _minimum(c, bound, inst, schema):
    return not (_number(inst) and inst < bound)


def _maximum(c, bound, inst, schema):
    return not (_number(inst) and inst > bound)


def _exclusive_minimum(c, bound, inst, schema):
    return not (_number(inst) and inst <= bound)


def _exclusive_maximum(c, bound, inst, schema):
    return not (_number(inst) and inst >= bound)


def _ref(c, ref, inst, schema):
    target = c.resolve(ref)
    return None if target is _UNKNOWN else c.check(target, inst)


def _all_of(c, subs, inst, schema):
    return _each(c, ((sub, inst) for sub in subs))


def _any_of(c, subs, inst, schema):
    results = [c.check(sub, inst) for sub in subs]
    if any(r is True for r in results):
        return True
    return None if any(r is None for r in results) else False


def _one_of(c, subs, inst, schema):
    results = [c.check(sub, inst) for sub in subs]
    if any(r is None for r in results):
        return None
    return results.count(True) == 1


def _not(c, sub, inst, schema):
    result = c.check(sub, inst)
    return None if result is None else not result


def _if(c, condition, inst, schema):
    result = c.check(condition, inst)
    if result is None:
        return None
    branch = "then" if result else "else"
    return c.check(schema[branch], inst) if branch in schema else True


_RULES = {
    "type": _type, "const": _const, "enum": _enum,
    "properties": _properties, "patternProperties": _pattern_properties,
    "additionalProperties": _additional_properties, "propertyNames": _property_names,
    "required": _required, "dependentRequired": _dependent_required,
    "minProperties": _min_properties, "maxProperties": _max_properties,
    "items": _items, "prefixItems": _prefix_items, "minItems": _min_items,
    "maxItems": _max_items, "uniqueItems": _unique_items,
    "minLength": _min_length, "maxLength": _max_length, "pattern": _pattern,
    "minimum": _minimum, "maximum": _maximum, "exclusiveMinimum": _exclusive_minimum,
    "exclusiveMaximum": _exclusive_maximum,
    "$ref": _ref, "allOf": _all_of, "anyOf": _any_of, "oneOf": _one_of, "not": _not,
    "if": _if,
}
