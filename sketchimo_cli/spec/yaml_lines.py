"""Reading a YAML file with the line of every value: the text prologue every loader shares
(UTF-8, a BOM dropped), a safe loader that refuses alias bombs and duplicate keys, and YAML
paths like `edits[2].stroke[0]` mapped to their lines (`line_of`)."""

from __future__ import annotations

import re

import yaml

from ..errors import SpecError

MAX_ALIAS_EXPANSION = 20   # walked YAML nodes per distinct node before we call it a bomb
MIN_NODES_FOR_BOMB = 200_000

_STR_TAG = "tag:yaml.org,2002:str"
_MERGE_TAG = "tag:yaml.org,2002:merge"
def decode_text(data: bytes | str, source: str) -> str:
    """A YAML file's text: UTF-8 (a BOM dropped), else one SpecError naming the byte."""
    if isinstance(data, str):
        return data[1:] if data.startswith("\ufeff") else data
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise SpecError(source, f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                        f"{exc.start})", line) from None


def join_path(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def line_of(lines: dict[str, int], path: str, default: int | None = None) -> int | None:
    """Line of a YAML path or of its nearest enclosing path (as Spec.line_of)."""
    while path:
        if path in lines:
            return lines[path]
        cut = max(path.rfind("."), path.rfind("["))
        path = path[:cut] if cut > 0 else ""
    return default


def path_text(path: str) -> str:
    return path or "top level"


class _LineRecorder:
    """Walks the composed YAML node tree: records the line of every path, rejects duplicate
    and non-string keys, recursive aliases and alias bombs."""

    def __init__(self, source: str):
        self.source = source
        self.lines: dict[str, int] = {}
        self.visits = 0
        self.distinct: set[int] = set()
        self.stack: set[int] = set()

    def fail(self, path: str, message: str, node: yaml.Node) -> None:
        raise SpecError(self.source, f"{path_text(path)}: {message}", node.start_mark.line + 1)

    def record(self, path: str, line: int, overwrite: bool) -> None:
        if overwrite or path not in self.lines:
            self.lines[path] = line

    def walk(self, node: yaml.Node, path: str, overwrite: bool = True) -> None:
        self.visits += 1
        self.distinct.add(id(node))
        if (self.visits > MIN_NODES_FOR_BOMB
                and self.visits > MAX_ALIAS_EXPANSION * len(self.distinct)):
            self.fail(path, "too many repeated YAML aliases", node)
        if isinstance(node, yaml.ScalarNode):
            return
        if id(node) in self.stack:
            self.fail(path, "a YAML alias refers to a node that contains it", node)
        self.stack.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                for i, item in enumerate(node.value):
                    child = join_path(path, i)
                    self.record(child, item.start_mark.line + 1, overwrite)
                    self.walk(item, child, overwrite)
            elif isinstance(node, yaml.MappingNode):
                self.walk_mapping(node, path, overwrite, {})
        finally:
            self.stack.discard(id(node))

    def walk_mapping(self, node: yaml.MappingNode, path: str, overwrite: bool,
                     seen: dict[str, int]) -> None:
        merges = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                merges.append(value_node)
                continue
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag != _STR_TAG:
                shown = key_node.value if isinstance(key_node, yaml.ScalarNode) else "?"
                self.fail(path, f"key {shown} is not a string (quote it)", key_node)
            key = key_node.value
            line = key_node.start_mark.line + 1
            if key in seen:
                if not overwrite:
                    continue  # a merged key that an explicit key (or earlier merge) overrides
                self.fail(path, f"duplicate key '{key}' (first on line {seen[key]})", key_node)
            seen[key] = line
            child = join_path(path, key)
            self.record(child, line, overwrite)
            self.walk(value_node, child, overwrite)
        # Merged keys (<<: *anchor) never override explicit ones, nor earlier merges.
        for merged in merges:
            sources = merged.value if isinstance(merged, yaml.SequenceNode) else [merged]
            for src in sources:
                if isinstance(src, yaml.MappingNode) and id(src) not in self.stack:
                    self.stack.add(id(src))
                    try:
                        self.walk_mapping(src, path, False, seen)
                    finally:
                        self.stack.discard(id(src))


class _MarkedTimestamps:
    """Bad timestamps (2020-13-45) are marked errors, not bare ValueErrors."""

    def construct_yaml_timestamp(self, node):
        try:
            return super().construct_yaml_timestamp(node)
        except ValueError as exc:
            raise yaml.constructor.ConstructorError(
                None, None, f"invalid date '{node.value}' ({exc})", node.start_mark) from None


class _Loader(_MarkedTimestamps, yaml.SafeLoader):
    """SafeLoader with marked timestamp errors."""


_Loader.add_constructor("tag:yaml.org,2002:timestamp", _Loader.construct_yaml_timestamp)


if hasattr(yaml, "CSafeLoader"):
    class _FastLoader(_MarkedTimestamps, yaml.CSafeLoader):
        """libyaml's C parser (about 7x faster on stroke arrays), the same constructors."""

    _FastLoader.add_constructor("tag:yaml.org,2002:timestamp",
                                _FastLoader.construct_yaml_timestamp)
else:  # PyYAML built without libyaml
    _FastLoader = None

# YAML 1.2's (and JSON's) floats: PyYAML reads YAML 1.1, where an exponent needs a dot, so
# `depth: 1e-4` (the README's own example) and json.dumps's `1e-05` were strings.
_FLOAT_1_2 = re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)[eE][-+]?[0-9]+$")
for _loader in (_Loader, _FastLoader):
    if _loader is not None:
        _loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_1_2,
                                      list("-+0123456789."))


def read_yaml(text: str, source: str) -> tuple[object, dict[str, int], int]:
    """YAML text -> (plain data, path -> line, line of the top-level node).

    libyaml's C parser reads it when PyYAML has it (the nodes carry the same lines); any
    problem is then reported by the pure-Python reader, so messages stay word for word.
    """
    if _FastLoader is not None:
        try:
            return _read_yaml(text, source, _FastLoader)
        except (SpecError, yaml.YAMLError, RecursionError, ValueError, TypeError):
            pass
    return _read_yaml(text, source, _Loader)


def _read_yaml(text: str, source: str, loader_class) -> tuple[object, dict[str, int], int]:
    loader = None
    try:
        loader = loader_class(text)
        node = loader.get_single_node()
        if node is None or (isinstance(node, yaml.ScalarNode) and node.value == ""
                            and node.tag == "tag:yaml.org,2002:null"):
            raise SpecError(source, "empty file (a spec needs 'sketchimo', 'cameras' and "
                            "'edits')", 1)
        recorder = _LineRecorder(source)
        recorder.walk(node, "")
        data = loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        message = f"invalid YAML: {exc.problem or exc.context}"
        if exc.context and exc.problem and exc.problem.startswith("but "):
            message = f"invalid YAML: {exc.context}, {exc.problem}"
        elif exc.context and exc.problem:
            message += f" ({exc.context}"
            if exc.context_mark is not None and mark is not None \
                    and exc.context_mark.line != mark.line:
                message += f" on line {exc.context_mark.line + 1}"
            message += ")"
        raise SpecError(source, message, mark.line + 1 if mark else None) from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        raise SpecError(source, f"invalid YAML: unacceptable character #x{exc.character:04x} "
                        "(control characters are not allowed)", line) from None
    except yaml.YAMLError as exc:
        raise SpecError(source, f"invalid YAML: {exc}") from None
    except RecursionError:
        raise SpecError(source, "invalid YAML: nested too deeply") from None
    except ValueError as exc:  # int() refuses a number of over 4300 digits
        raise SpecError(source, "invalid YAML: a number with too many digits to read"
                        if "digits" in str(exc) else f"invalid YAML: {exc}") from None
    finally:
        if loader is not None:
            loader.dispose()
    return data, recorder.lines, node.start_mark.line + 1


# --------------------------------------------------------------------------- schema errors
