"""spec.schema_fast, the loaders' check without jsonschema: it finds valid exactly the
documents jsonschema finds valid (the examples, the shared-clip specs, the built-in
profiles, a manifest, and seeded mutations of each), answers "not sure" (so jsonschema
runs) where it cannot tell, and keeps jsonschema off the edit path."""

from __future__ import annotations

import copy
import json
import random
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

from sketchimo_cli.motion.profiles import PROFILE_DIR, profile_schema
from sketchimo_cli.spec import schema_fast
from sketchimo_cli.spec.manifest import batch_schema
from sketchimo_cli.spec.schema import spec_schema, strokes_checked
from sketchimo_cli.spec.yaml_lines import read_yaml

ROOT = Path(__file__).resolve().parents[1]
REAL_VALID = schema_fast.valid  # conftest wraps the module's name with a cross-check

MANIFEST = {"sketchimo_batch": 1, "max_residual_px": 2.5, "strict": False, "jobs": [
    {"clip": "a.bvh", "spec": "a.yaml", "output": "out/a.bvh", "report": "out/a.json"},
    {"clip": "b.bvh", "spec": "b.yaml", "output": "out/b.bvh", "golden": "g.bvh",
     "tol": 0.01, "max_residual_px": 100},
]}


def _documents() -> list[tuple[str, dict, object]]:
    docs = []
    for path in sorted((ROOT / "stroke_specs" / "examples").glob("*.yaml")) + sorted(
            (ROOT / "tests" / "specs").glob("*.yaml")):
        docs.append((path.name, spec_schema(), read_yaml(path.read_text(), str(path))[0]))
    for path in sorted(PROFILE_DIR.glob("*.yaml")):
        docs.append((path.name, profile_schema(), read_yaml(path.read_text(), str(path))[0]))
    docs.append(("manifest", batch_schema(), MANIFEST))
    return docs


DOCUMENTS = _documents()


@pytest.mark.parametrize("name,schema,doc", DOCUMENTS, ids=[d[0] for d in DOCUMENTS])
def test_every_shipped_document_is_valid_without_jsonschema(name, schema, doc):
    assert jsonschema.Draft202012Validator(schema).is_valid(doc)
    assert REAL_VALID(schema, doc) is True
    if schema is spec_schema():
        assert REAL_VALID(schema, strokes_checked(doc)) is True


_VALUES = [None, True, False, 0, 1, -1, 2, 3, 0.0, 0.5, 1.0, 1.5, -2.5, 100, 1e9,
           float("nan"), float("inf"), "", "x", "line", "screen", "auto", "LeftHand", "hips",
           "joint_path", "ball", "hinge", [], [1], [1, 2], [1, 2, 3], [[1, 2], [3, 4]],
           [0, 0, 1], {}, {"a": 1}, {"weight": 2}, {"joint_path": "LeftHand"}]
_KEYS = ["extra", "weight", "level", "space", "target", "range", "brush", "stroke", "camera",
         "pins", "t_c", "joint_path", "local", "dynamic", "dof", "axis", "axes", "limits",
         "match", "name", "golden", "tol", "report", "strict"]


def _paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, path + (i,))


def _mutated(doc, rng: random.Random):
    doc = copy.deepcopy(doc)
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        path = rng.choice(list(_paths(doc)))
        if not path:
            continue
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        key, op = path[-1], rng.random()
        value = parent[key]
        if op < 0.25:
            del parent[key]
        elif op < 0.55:
            parent[key] = copy.deepcopy(rng.choice(_VALUES))
        elif op < 0.7 and isinstance(parent, dict):
            parent[rng.choice(_KEYS)] = copy.deepcopy(rng.choice(_VALUES + [value]))
        elif op < 0.85 and isinstance(value, (int, float)) and not isinstance(value, bool):
            parent[key] = rng.choice([-value, value + 1, value - 1, 0, value + 0.5,
                                      float(value), True])
        elif isinstance(value, list) and value:
            value.append(copy.deepcopy(rng.choice(value)))
        else:
            parent[key] = copy.deepcopy(rng.choice(_VALUES))
    return doc


@pytest.mark.parametrize("seed", range(4))
def test_mutated_documents_are_valid_exactly_when_jsonschema_says_so(seed):
    rng = random.Random(seed)
    validators = {}
    counts = {"valid": 0, "invalid": 0}
    for _ in range(1500):
        _, schema, doc = rng.choice(DOCUMENTS)
        if schema is spec_schema() and rng.random() < 0.7:
            doc = strokes_checked(doc)
        doc = _mutated(doc, rng)
        key = id(schema)
        validators.setdefault(key, jsonschema.Draft202012Validator(schema))
        expected = validators[key].is_valid(doc)
        assert REAL_VALID(schema, doc) is expected, json.dumps(doc)[:500]
        counts["valid" if expected else "invalid"] += 1
    assert counts["valid"] > 150 and counts["invalid"] > 150  # both sides exercised


@pytest.mark.parametrize("schema,doc,expected", [
    ({"const": 1}, True, False),                        # True is not 1, as in jsonschema
    ({"const": 1}, 1.0, True),
    ({"enum": [0, "a"]}, False, False),
    ({"type": "integer"}, 2.0, True),                   # a whole float is an integer
    ({"type": "integer"}, True, False),
    ({"type": "number", "minimum": 0}, float("nan"), True),  # jsonschema: nan < 0 is False
    ({"uniqueItems": True}, [1, True], True),
    ({"uniqueItems": True}, [[1], [1.0]], False),
    ({"items": {"type": "string"}, "prefixItems": [{"type": "integer"}]}, [1, "a"], True),
    ({"if": {"required": ["a"]}, "then": {"required": ["b"]}, "else": {"maxProperties": 0}},
     {"a": 1}, False),
    ({"oneOf": [{"type": "integer"}, {"type": "number"}]}, 1, False),
    ({"additionalProperties": False, "patternProperties": {"^x_": {}}}, {"x_1": 1}, True),
])
def test_keywords_read_as_jsonschema_reads_them(schema, doc, expected):
    assert jsonschema.Draft202012Validator(schema).is_valid(doc) is expected
    assert REAL_VALID(schema, doc) is expected


@pytest.mark.parametrize("schema,doc", [
    ({"contains": {"type": "string"}}, ["a"]),           # a keyword not read here
    ({"not": {"format": "email"}}, "x"),                 # ... under `not`: never a guess
    ({"$ref": "other.json#/a"}, 1),                      # a reference outside the document
    ({"type": "object"}, {1: "x"}),                      # a key YAML could give, not JSON
    ({"type": "string"}, b"bytes"),
])
def test_what_it_cannot_read_goes_to_jsonschema(schema, doc):
    assert REAL_VALID(schema, doc) is False


def test_an_edit_and_a_pooled_batch_process_load_no_jsonschema(tmp_path):
    """A valid spec is checked without jsonschema; a pool's batch process (which checks the
    manifest) loads neither jsonschema nor numpy."""
    manifest = tmp_path / "m.yaml"
    manifest.write_text(json.dumps({"sketchimo_batch": 1, "jobs": [
        {"clip": str(ROOT / "sample_motions" / "wave.bvh"),
         "spec": str(ROOT / "stroke_specs" / "examples" / s), "output": str(tmp_path / f"{i}.bvh"),
         "max_residual_px": 100}
        for i, s in enumerate(["wave_hand_path.yaml", "wave_hand_smooth.yaml"])]}))
    code = ("import sys\nfrom sketchimo_cli import api\n"
            f"api.edit_clip({str(ROOT / 'sample_motions' / 'wave.bvh')!r}, "
            f"{str(ROOT / 'stroke_specs' / 'examples' / 'wave_hand_path.yaml')!r})\n"
            "print('jsonschema' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False"]
    code = ("import sys\nfrom sketchimo_cli.batch import load_manifest, run_batch\n"
            f"r = run_batch(load_manifest({str(manifest)!r}), jobs=2)\n"
            "print(r.ok, 'jsonschema' in sys.modules, 'numpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["True", "False", "False"]
