"""Compile small casadi kernels to C (-O1) once and cache the shared object on disk.

Compiled kernels run 3-4x faster than casadi's virtual machine; a cached `.so` reloads in
about a millisecond. The cache key is the sha256 of the generated C source, so a changed
kernel never reuses a stale object. Without a C compiler (or with SKETCHIMO_JIT=0) the
kernels run interpreted, with the same results up to floating-point rounding.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from .. import signals


def cache_dir() -> Path:
    base = os.environ.get("SKETCHIMO_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "sketchimo")
    return Path(base)


def _compiler() -> str | None:
    if os.environ.get("SKETCHIMO_JIT", "1") == "0":
        return None
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


def compile_function(fn: ca.Function, with_reverse: bool = False) -> tuple[ca.Function, bool]:
    """The compiled equivalent of `fn` and whether a compiler ran now (False when cached or
    when no compiler is available). `with_reverse` also compiles its reverse-mode derivative,
    so casadi can differentiate the compiled function."""
    cc = _compiler()
    if cc is None:
        return fn, False
    with tempfile.TemporaryDirectory() as tmp:
        name = fn.name()
        source = Path(tmp) / f"{name}.c"
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        gen.add(fn)
        if with_reverse:
            gen.add(fn.reverse(1))
        gen.generate(tmp + os.sep)
        code = source.read_bytes()
        digest = hashlib.sha256(code + b"-O1").hexdigest()[:24]
        target = cache_dir() / f"{name}_{digest}.so"
        built = False
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = Path(tmp) / "out.so"
            run = subprocess.run([cc, "-O1", "-fPIC", "-shared", str(source), "-o",
                                  str(partial), "-lm"], capture_output=True)
            if run.returncode != 0:
                return fn, False
            with signals.deferred():  # a signal here would leave the staged copy behind
                staged = None
                try:
                    fd, staged = tempfile.mkstemp(dir=target.parent, suffix=".so.tmp")
                    os.close(fd)
                    shutil.copyfile(partial, staged)
                    os.replace(staged, target)  # atomic: workers never load a partial file
                except OSError:  # the cache cannot take it (full disk): run uncompiled
                    if staged:
                        Path(staged).unlink(missing_ok=True)
                    return fn, False
            built = True
    return ca.external(name, str(target)), built
