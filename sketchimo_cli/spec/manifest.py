"""Batch manifests (format `batch_v1.schema.json`, described in stroke_specs/BATCH.md): read
and checked with the spec loader's YAML-with-lines reader and its error style, every problem
one line `manifest.yaml:LINE: jobs[3].clip: no such file 'x.bvh'`. All manifest problems are
found before anything runs and raised together as one `ManifestError`."""

from __future__ import annotations

import functools
import json
import math
import os
import stat
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import SpecError
from ..fileio import STDOUT, name_too_long, read_input
from .schema_errors import explain, number_text, raise_first_error
from .schema_fast import Validator
from .yaml_lines import decode_text, join_path, line_of, read_yaml

if TYPE_CHECKING:
    import jsonschema

BATCH_VERSION = 1
SCHEMA_FILE = "batch_v1.schema.json"
DEFAULT_MAX_RESIDUAL_PX = 3.0
PATH_KEYS = ("clip", "spec", "output", "report", "html", "svg_dir", "golden")
INPUT_KEYS = ("clip", "spec", "golden")
OUTPUT_KEYS = ("output", "report", "html")
INPUT_WHAT = {"clip": "a BVH clip", "spec": "a stroke spec", "golden": "a BVH clip"}


# --------------------------------------------------------------------------- the manifest

class ManifestError(SpecError):
    """Every problem of a manifest, in file order; the exception itself reads as the first."""

    def __init__(self, problems: list[SpecError]):
        self.problems = list(problems)
        first = self.problems[0]
        super().__init__(first.source, first.message, first.line)

    def lines(self) -> list[str]:
        """One line per problem: `manifest.yaml:LINE: jobs[3].clip: ...`."""
        return [p.one_line() for p in self.problems]


@dataclass
class Job:
    """One job of a manifest. Paths are absolute; `given` holds them as the manifest wrote
    them (relative to the manifest's folder), which is how reports and summaries name them."""

    index: int
    path: str                 # YAML path, "jobs[3]"
    line: int | None          # line of the job in the manifest
    clip: str
    spec: str
    output: str
    report: str | None
    golden: str | None
    tol: float | None
    max_residual_px: float
    given: dict[str, str] = field(default_factory=dict)
    page: str | None = None   # the job's HTML report, when the batch writes an index
    html: str | None = None
    svg_dir: str | None = None
    strict: bool = False

    def name(self, key: str) -> str | None:
        """The file name (no folders) of a path field, as the manifest gave it."""
        text = self.given.get(key)
        return Path(text).name if text else None


@dataclass
class Manifest:
    """A checked manifest: its jobs in file order, and the line of every YAML path."""

    path: str                 # as given to load_manifest
    folder: str               # absolute: relative paths in the manifest start here
    version: int
    max_residual_px: float
    jobs: list[Job]
    lines: dict[str, int] = field(default_factory=dict)
    html_dir: str | None = None  # absolute: the folder of the HTML index and job pages

    def line_of(self, path: str) -> int | None:
        return line_of(self.lines, path)


@functools.lru_cache(maxsize=1)
def batch_schema() -> dict:
    """The version-1 batch manifest JSON Schema (draft 2020-12) as a dict."""
    # beside this module: importlib.resources would load zipfile and its readers (2-3 ms)
    text = Path(__file__).with_name(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


@functools.lru_cache(maxsize=1)
def _validator() -> Validator:
    return Validator(batch_schema())


def load_manifest(path: str | os.PathLike) -> Manifest:
    """Read and check a manifest file; raise ManifestError listing every problem.

    Checks, after the schema: every clip, spec and golden exists and is a readable file;
    every output and report folder exists and is writable, and no output or report is a
    folder, another job's output or report, any job's input, or the manifest itself.
    """
    source = str(path)
    p = Path(path)
    try:
        data = read_input(path, "a batch manifest", SpecError)
    except SpecError as exc:  # no such file, a folder, a device, ...
        raise ManifestError([exc]) from None
    return parse_manifest(data, source, _folder(source), manifest_file=p)


def _folder(path: str) -> str | None:
    """Where a manifest's relative paths start: its folder; for a manifest read from a
    stream (`-`, a pipe through /dev/stdin, `<(...)`'s /dev/fd/N) the working folder, and
    for a /dev or /proc name of a file (`/dev/stdin < m.yaml`) that file's folder (/dev
    was taken for the folder: the jobs' outputs were written into /dev)."""
    if path == STDOUT:  # '-': stdin here
        return None
    parent = os.path.dirname(path) or "."
    real_parent = os.path.realpath(parent)
    if real_parent != "/dev" and not real_parent.startswith("/proc/"):
        return parent
    real = os.path.realpath(path)
    try:
        regular = stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        regular = False
    return os.path.dirname(real) if regular and not real.startswith(("/proc/", "/dev/")) else None


def parse_manifest(data: bytes | str, source: str = "<manifest>",
                   folder: str | os.PathLike | None = None,
                   manifest_file: str | os.PathLike | None = None) -> Manifest:
    """Parse manifest text as `load_manifest` does; relative paths start at `folder` (default:
    the working directory). `manifest_file`, when given, counts as an input nothing may
    overwrite."""
    try:
        tree, lines, root_line = _read_manifest_yaml(data, source)
        if isinstance(tree, dict) and "html" in tree:
            raise SpecError(source, "html: the top-level HTML folder is now 'html_dir' (a "
                            "job's 'html' is its page file); rename the key",
                            line_of(lines, "html"))
        raise_first_error(_validator(), tree, lines, root_line, source, _explain_batch)
        _check_finite(tree, lines, source)
        _check_names(tree, lines, source)
    except SpecError as exc:
        raise ManifestError([exc]) from None
    base = os.path.abspath(folder if folder is not None else os.getcwd())
    default_limit = float(tree.get("max_residual_px", DEFAULT_MAX_RESIDUAL_PX))
    default_strict = bool(tree.get("strict", False))
    jobs = []
    for i, raw in enumerate(tree["jobs"]):
        jpath = join_path("jobs", i)
        given = {k: raw[k] for k in PATH_KEYS if k in raw}
        paths = {k: os.path.abspath(os.path.join(base, v)) for k, v in given.items()}
        jobs.append(Job(
            index=i, path=jpath, line=line_of(lines, jpath), clip=paths["clip"],
            spec=paths["spec"], output=paths["output"], report=paths.get("report"),
            golden=paths.get("golden"),
            tol=float(raw["tol"]) if "tol" in raw else None,
            max_residual_px=float(raw.get("max_residual_px", default_limit)), given=given,
            html=paths.get("html"), svg_dir=paths.get("svg_dir"),
            strict=bool(raw.get("strict", default_strict))))
    manifest = Manifest(source, base, int(tree["sketchimo_batch"]), default_limit, jobs, lines)
    if "html_dir" in tree:
        manifest = with_html_dir(manifest, os.path.join(base, tree["html_dir"]))
    problems = _check_files(manifest, manifest_file)
    if manifest.html_dir is not None and not os.path.isdir(manifest.html_dir):
        problems.append(SpecError(source, f"html_dir: folder '{tree['html_dir']}' does not "
                                  "exist", manifest.line_of("html_dir")))
    if problems:
        raise ManifestError(problems)
    return manifest


def _read_manifest_yaml(data: bytes | str, source: str) -> tuple[dict, dict[str, int], int]:
    text = decode_text(data, source)
    try:
        tree, lines, root_line = read_yaml(text, source)
    except SpecError as exc:
        if exc.message.startswith("empty file"):
            raise SpecError(source, "empty file (a batch manifest needs 'sketchimo_batch' and "
                            "'jobs')", exc.line) from None
        raise
    if isinstance(tree, dict) and "sketchimo" in tree and not {"sketchimo_batch", "jobs"} & set(
            tree):
        raise SpecError(source, "top level: this is a stroke spec, not a batch manifest (a "
                        "manifest has 'sketchimo_batch: 1' and 'jobs'; see "
                        "stroke_specs/BATCH.md)", root_line)
    return tree, lines, root_line


def _explain_batch(error: jsonschema.ValidationError) -> tuple[str, str]:
    path = ""
    for part in error.absolute_path:
        path = join_path(path, part)
    if error.validator == "const" and path == "sketchimo_batch":
        value = error.instance
        shown = number_text(value) if isinstance(value, (int, float)) and not isinstance(
            value, bool) else f"'{value}'" if isinstance(value, str) else str(value)
        return path, (f"unsupported manifest version {shown}: this sketchimo reads version "
                      f"{BATCH_VERSION}")
    if error.validator == "dependentRequired" and isinstance(error.instance, dict):
        for key, needs in error.validator_value.items():
            missing = [n for n in needs if n not in error.instance]
            if key in error.instance and missing:
                if key == "tol":
                    return join_path(path, key), ("'tol' is only used with 'golden' (give the "
                                              "golden clip to compare with, or remove tol)")
                return join_path(path, key), (f"'{key}' needs '{missing[0]}' (the largest allowed "
                                          "world-position distance to the golden clip, in the "
                                          "clip's file units)")
    return explain(error)


def _check_finite(tree: dict, lines: dict[str, int], source: str) -> None:
    """YAML .nan and .inf pass a JSON Schema `number` and its bounds; refuse them."""
    numbers = [("max_residual_px", tree.get("max_residual_px"))]
    for i, raw in enumerate(tree["jobs"]):
        numbers += [(join_path(join_path("jobs", i), k), raw.get(k))
                    for k in ("tol", "max_residual_px")]
    for path, value in numbers:
        try:
            finite = value is None or math.isfinite(float(value))
        except OverflowError:
            finite = False
        if not finite:
            raise SpecError(source, f"{path}: must be a finite number (got {number_text(value)})",
                            line_of(lines, path))


def _check_names(tree: dict, lines: dict[str, int], source: str) -> None:
    """A path holding a NUL byte names no file: refused with its line (os.stat raised a
    ValueError that named neither the job nor the key)."""
    names = [("html_dir", tree.get("html_dir"))]
    for i, raw in enumerate(tree["jobs"]):
        names += [(join_path(join_path("jobs", i), k), raw.get(k)) for k in PATH_KEYS]
    for path, value in names:
        if isinstance(value, str) and "\0" in value:
            raise SpecError(source, f"{path}: a file name cannot hold a NUL byte",
                            line_of(lines, path))


def _identity(path: str) -> set[tuple]:
    """Keys under which two paths are the same file: the resolved path and, for an existing
    file, its device and inode (hard links, case-insensitive file systems)."""
    keys: set[tuple] = {("path", os.path.normcase(os.path.realpath(path)))}
    try:
        st = os.stat(path)
    except OSError:
        return keys
    keys.add(("inode", st.st_dev, st.st_ino))
    return keys


def _note(seen: dict[tuple, tuple[int, str]], keys: set[tuple], name: str) -> None:
    """Remember `name` (in order) under each identity key no earlier path had."""
    for key in keys:
        seen.setdefault(key, (len(seen), name))


def _seen(seen: dict[tuple, tuple[int, str]], keys: set[tuple]) -> str | None:
    """The earliest path remembered under any of `keys`, or None."""
    hits = [seen[key] for key in keys if key in seen]
    return min(hits)[1] if hits else None


def _input_problem(abs_path: str, text: str, key: str) -> str | None:
    if not os.path.exists(abs_path):
        hint = ""
        if not os.path.isabs(text) and os.path.exists(text) \
                and os.path.abspath(text) != abs_path:
            hint = (" (paths are relative to the manifest's folder; this one exists relative "
                    "to the working directory)")
        return f"no such file '{text}'{hint}"
    if os.path.isdir(abs_path):
        return f"'{text}' is a directory, not {INPUT_WHAT[key]}"
    if not os.access(abs_path, os.R_OK):
        return f"cannot read '{text}' (permission denied)"
    return None


def _output_problem(abs_path: str, text: str) -> str | None:
    if text == "-":  # stdout carries the summary; a file named '-' is surely not meant
        return "'-' (stdout) is not a job output: give a file name"
    if os.path.isdir(abs_path):
        return f"'{text}' is a directory"
    parent = os.path.dirname(abs_path)
    shown = os.path.dirname(text) or "."
    if not os.path.isdir(parent):
        return f"output folder '{shown}' does not exist"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"output folder '{shown}' is not writable"
    return name_too_long(abs_path)


def with_html_dir(manifest: Manifest, folder: str | os.PathLike) -> Manifest:
    """The manifest with an HTML folder: each job writes its report page there
    (`job-003-name.html`) and the batch an `index.html` linking them."""
    html_dir = os.path.abspath(folder)
    jobs = [replace(job, page=os.path.join(html_dir, page_name(job))) for job in manifest.jobs]
    return replace(manifest, jobs=jobs, html_dir=html_dir)


def page_name(job: Job) -> str:
    return f"job-{job.index:03d}-{Path(job.output).stem}.html"


def _folder_problem(abs_path: str, text: str) -> str | None:
    if not os.path.isdir(abs_path):
        return f"SVG folder '{text}' does not exist"
    if not os.access(abs_path, os.W_OK | os.X_OK):
        return f"SVG folder '{text}' is not writable"
    return None


def _check_files(manifest: Manifest, manifest_file: str | os.PathLike | None) \
        -> list[SpecError]:
    """Every file-system problem of every job, in file order."""
    problems: list[tuple[int, int, SpecError]] = []

    def fail(path: str, message: str) -> None:
        line = manifest.line_of(path)
        problems.append((line if line is not None else 0, len(problems),
                         SpecError(manifest.path, f"{path}: {message}", line)))

    # identity key -> the first path with it (dicts: a manifest of thousands of jobs is
    # checked in linear time)
    inputs: dict[tuple, tuple[int, str]] = {}
    if manifest_file is not None:
        _note(inputs, _identity(os.path.abspath(manifest_file)), "the manifest itself")
    for job in manifest.jobs:
        for key in INPUT_KEYS:
            abs_path = getattr(job, key)
            if abs_path is None:
                continue
            where = join_path(job.path, key)
            problem = _input_problem(abs_path, job.given[key], key)
            if problem:
                fail(where, problem)
            line = manifest.line_of(where)
            _note(inputs, _identity(abs_path), f"{where} (line {line})")

    outputs: dict[tuple, tuple[int, str]] = {}
    folders: dict[tuple, tuple[int, str]] = {}
    for job in manifest.jobs:
        if job.svg_dir is not None:
            where = join_path(job.path, "svg_dir")
            problem = _folder_problem(job.svg_dir, job.given["svg_dir"])
            ids = _identity(job.svg_dir)
            hit = _seen(folders, ids)
            if problem is None and hit is not None:
                problem = f"'{job.given['svg_dir']}' is also the SVG folder of {hit}"
            if problem:
                fail(where, problem)
            _note(folders, ids, f"{where} (line {manifest.line_of(where)})")
        for key in OUTPUT_KEYS:
            abs_path = getattr(job, key)
            if abs_path is None:
                continue
            where = join_path(job.path, key)
            text = job.given[key]
            ids = _identity(abs_path)
            problem = _output_problem(abs_path, text)
            if problem is None:
                hit = _seen(inputs, ids)
                if hit is not None:
                    problem = f"'{text}' would overwrite the input {hit}"
            if problem is None:
                hit = _seen(outputs, ids)
                if hit is not None:
                    problem = (f"'{text}' is also written by {hit} (every output and report "
                               "must be a different file)")
            if problem:
                fail(where, problem)
            _note(outputs, ids, f"{where} (line {manifest.line_of(where)})")
    return [p for _, _, p in sorted(problems, key=lambda t: (t[0], t[1]))]


# --------------------------------------------------------------------------- running
