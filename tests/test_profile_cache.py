"""motion.profiles.cache: the built-in profiles read from one checked JSON file in the user's
cache folder, keyed by their content; the same profiles as reading the YAML, and never a
stale, damaged or unwritable cache taken for one."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sketchimo_cli.motion import profiles
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.profiles import PROFILE_DIR, cache, model, reader

from .conftest import SAMPLES, shared_clips


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty cache folder, and no entry read in this process yet."""
    monkeypatch.setenv("SKETCHIMO_CACHE", str(tmp_path / "cache"))
    cache._entries.cache_clear()
    reader._parse_yaml.cache_clear()
    reader.detect_rule.cache_clear()
    yield tmp_path / "cache"
    cache._entries.cache_clear()
    reader._parse_yaml.cache_clear()
    reader.detect_rule.cache_clear()


def _cache_files(folder: Path) -> list[Path]:
    return sorted(folder.glob("profiles_*.json")) if folder.is_dir() else []


def _same(a: profiles.Profile, b: profiles.Profile) -> None:
    assert (a.name, a.source, sorted(a.joints)) == (b.name, b.source, sorted(b.joints))
    for j, dof in a.joints.items():
        other = b.joints[j]
        assert np.array_equal(dof.axes, other.axes)
        assert (dof.limits_deg, dof.rigidity, dof.kind) == (other.limits_deg, other.rigidity,
                                                            other.kind)


def _skeletons():
    clips = sorted(SAMPLES.glob("*.bvh")) + shared_clips()
    return [read_bvh(c).skeleton for c in clips]


def test_the_cached_profiles_are_those_the_yaml_gives(fresh, monkeypatch):
    skeletons = _skeletons()
    monkeypatch.setattr(reader, "builtin_entry", lambda path: None)   # the YAML itself
    read = [[profiles.load_profile(n, s) for n in profiles.builtin_profiles()]
            for s in skeletons]
    detected = [profiles.detect_profile(s) for s in skeletons]
    monkeypatch.undo()
    assert _cache_files(fresh) == []
    monkeypatch.setenv("SKETCHIMO_CACHE", str(fresh))
    for _ in range(2):   # written, then read back (in a fresh process's state)
        cache._entries.cache_clear()
        reader._parse_yaml.cache_clear()
        reader.detect_rule.cache_clear()
        for s, expected in zip(skeletons, read):
            for name, profile in zip(profiles.builtin_profiles(), expected):
                _same(profiles.load_profile(name, s), profile)
        for s, expected in zip(skeletons, detected):
            _same(profiles.detect_profile(s), expected)
        assert len(_cache_files(fresh)) == 1


def test_a_new_process_reads_the_cache_file(fresh):
    code = ("from sketchimo_cli.motion import profiles\n"
            "from sketchimo_cli.motion.bvh import read_bvh\n"
            "from sketchimo_cli.spec import yaml_lines\n"
            "calls = []\n"
            "real = yaml_lines.read_yaml\n"
            "yaml_lines.read_yaml = lambda *a: calls.append(a) or real(*a)\n"
            f"p = profiles.detect_profile(read_bvh({str(SAMPLES / 'wave.bvh')!r}).skeleton)\n"
            "print(p.name, len(calls))")
    env = {"SKETCHIMO_CACHE": str(fresh), "PATH": "/usr/bin:/bin"}
    first = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=env, check=True).stdout.split()
    second = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env=env, check=True).stdout.split()
    assert first[0] == second[0] == "sketchimo_sample"
    assert int(first[1]) == len(list(PROFILE_DIR.glob("*.yaml"))) and second[1] == "0"


def _copy_dir(tmp_path: Path, monkeypatch) -> Path:
    folder = tmp_path / "profiles"
    shutil.copytree(PROFILE_DIR, folder, ignore=shutil.ignore_patterns("*.py", "__pycache__"))
    monkeypatch.setattr(model, "PROFILE_DIR", folder)
    return folder


def test_an_edited_profile_is_read_anew(fresh, tmp_path, monkeypatch):
    folder = _copy_dir(tmp_path, monkeypatch)
    data, _ = cache.builtin_entry(folder / "cmu.yaml")
    assert data["name"] == "cmu"
    text = (folder / "cmu.yaml").read_text()
    (folder / "cmu.yaml").write_text(text.replace("name: cmu", "name: cmu_edited", 1))
    data, _ = cache.builtin_entry(folder / "cmu.yaml")
    assert data["name"] == "cmu_edited"
    assert len(_cache_files(fresh)) == 2
    (folder / "cmu.yaml").write_text(text)   # back: the first file's key again
    assert cache.builtin_entry(folder / "cmu.yaml")[0]["name"] == "cmu"


def test_a_profile_failing_its_schema_leaves_the_cache_out(fresh, tmp_path, monkeypatch):
    folder = _copy_dir(tmp_path, monkeypatch)
    (folder / "zz_bad.yaml").write_text("profile: 1\nname: bad\njoints: [{dof: hinge}]\n")
    assert cache.builtin_entry(folder / "cmu.yaml") is None
    assert _cache_files(fresh) == []


@pytest.mark.parametrize("damage", ["flip", "truncate", "garbage", "other_key"])
def test_a_damaged_cache_file_is_read_as_none(fresh, damage):
    path = PROFILE_DIR / "cmu.yaml"
    expected = cache.builtin_entry(path)
    (target,) = _cache_files(fresh)
    raw = target.read_bytes()
    head, body = raw.split(b"\n", 1)
    if damage == "flip":
        i = body.index(b"cmu")   # still JSON, another name: only the checksum tells
        raw = head + b"\n" + body[:i] + b"cmv" + body[i + 3:]
    elif damage == "truncate":
        raw = raw[: len(raw) // 2]
    elif damage == "garbage":
        raw = b"\x00\xff not a cache\n{"
    else:
        raw = b"0" * 64 + raw[64:]
    target.write_bytes(raw)
    cache._entries.cache_clear()
    assert cache.builtin_entry(path) == expected
    assert json.loads(target.read_bytes().split(b"\n", 1)[1])  # written whole again


def test_an_unwritable_cache_folder_reads_the_yaml(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("SKETCHIMO_CACHE", str(tmp_path / "file" / "cache"))
    cache._entries.cache_clear()
    try:
        data, lines = cache.builtin_entry(PROFILE_DIR / "cmu.yaml")
    finally:
        cache._entries.cache_clear()
    assert data["name"] == "cmu" and lines["name"] >= 1


def test_a_profile_file_not_built_in_is_never_cached(fresh, tmp_path):
    other = tmp_path / "cmu.yaml"
    shutil.copy(PROFILE_DIR / "cmu.yaml", other)
    assert cache.builtin_entry(other) is None
    assert _cache_files(fresh) == []
