"""The built-in profiles as read once per machine: every built-in profile file's YAML (data
and lines), checked against the schema, kept in one JSON file in the user's cache folder
(`SKETCHIMO_CACHE`, default ~/.cache/sketchimo, as the solver kernels), so a process picks
its skeleton's profile without parsing seven YAML files (20-40 ms of each process's start).

The file's name and its first line carry a key: a hash of everything that decides its
content (each built-in file's name and bytes, the schema, the YAML reader's source, PyYAML's
version), so an edited profile, another tree's reader or another PyYAML never read a stale
entry; the first line also holds the hash of the rest, so a damaged file is read as no file.
It is written to a temporary file and renamed into place (concurrent processes write the same
bytes); a cache folder that cannot be written only means each process reads the YAML again.
Any problem (a profile that fails its schema, say) leaves the cache out: the files are then
read and checked as before, with the same messages.
"""

from __future__ import annotations

import contextlib
import json
import os
from functools import lru_cache
from pathlib import Path

from ...fileio import sha256

FORMAT = 1


def cache_dir() -> Path:
    """The kernel cache's folder (solve.jit.cache_dir, which loads casadi)."""
    base = os.environ.get("SKETCHIMO_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "sketchimo")
    return Path(base)


def builtin_entry(path: Path) -> tuple[dict, dict[str, int]] | None:
    """A built-in profile file's (data, lines) as read_yaml gives them (checked against the
    schema; a fresh copy each call), or None where the cache cannot say (not a built-in, or
    the cache is out)."""
    from .model import PROFILE_DIR

    if path.parent != PROFILE_DIR:
        return None
    try:
        files = tuple(sorted(PROFILE_DIR.glob("*.yaml")))
        stamp = tuple((p.name, *_stat(p)) for p in files)
    except OSError:
        return None
    texts = _entries(stamp)
    if texts is None or path.name not in texts:
        return None
    data, lines = json.loads(texts[path.name])
    return data, lines


def _stat(path: Path) -> tuple[int, int]:
    st = path.stat()
    return st.st_mtime_ns, st.st_size


@lru_cache(maxsize=4)
def _entries(stamp: tuple) -> dict[str, str] | None:
    """File name -> JSON [data, lines] of every built-in profile, from the cache file, else
    read and checked now (and the cache file written); None when any of them fails."""
    from .model import PROFILE_DIR

    try:
        sources = {name: (PROFILE_DIR / name).read_bytes() for name, *_ in stamp}
        key = _key(sources)
    except OSError:
        return None
    target = cache_dir() / f"profiles_{key[:24]}.json"
    texts = _read(target, key)
    if texts is not None and set(texts) == set(sources):
        return texts
    texts = _parse_all(sources)
    if texts is not None:
        _write(target, key, texts)
    return texts


def _key(sources: dict[str, bytes]) -> str:
    import yaml

    from ...spec import yaml_lines
    from .model import PROFILE_DIR, SCHEMA_FILE

    digest = sha256(f"sketchimo profiles {FORMAT} {yaml.__version__} "
                    f"{getattr(yaml, '__with_libyaml__', False)}\n".encode())
    digest.update(Path(yaml_lines.__file__).read_bytes())
    digest.update((PROFILE_DIR / SCHEMA_FILE).read_bytes())
    for name, data in sorted(sources.items()):
        digest.update(f"\n{name} {len(data)}\n".encode())
        digest.update(data)
    return digest.hexdigest()


def _parse_all(sources: dict[str, bytes]) -> dict[str, str] | None:
    from ...spec import schema_fast
    from ...spec.yaml_lines import read_yaml
    from .reader import profile_schema

    texts = {}
    for name, data in sources.items():
        try:
            tree, lines, _ = read_yaml(data.decode("utf-8"), name)
        except Exception:  # read as before, and reported so, by the reader
            return None
        if not isinstance(tree, dict) or not schema_fast.valid(profile_schema(), tree):
            return None
        texts[name] = json.dumps([tree, lines])
    return texts


def _read(target: Path, key: str) -> dict[str, str] | None:
    try:
        raw = target.read_bytes()
    except OSError:
        return None
    head, _, body = raw.partition(b"\n")
    try:
        stored_key, checksum = head.decode("ascii").split()
        if stored_key != key or sha256(body).hexdigest() != checksum:
            return None
        texts = json.loads(body)
    except (ValueError, UnicodeDecodeError):
        return None
    if not isinstance(texts, dict) or not all(isinstance(t, str) for t in texts.values()):
        return None
    return texts


def _write(target: Path, key: str, texts: dict[str, str]) -> None:
    import tempfile  # once a machine: not loaded by every process that reads the cache

    body = json.dumps(texts, sort_keys=True).encode()
    data = f"{key} {sha256(body).hexdigest()}\n".encode() + body
    with contextlib.suppress(OSError):
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, staged = tempfile.mkstemp(prefix=".profiles-", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.replace(staged, target)
        except OSError:
            with contextlib.suppress(OSError):
                os.unlink(staged)
            raise
