"""Compile small casadi kernels to C (-O1) once and cache the shared object on disk.

Compiled kernels run 3-4x faster than casadi's virtual machine; a cached `.so` reloads in
about a millisecond. The cache key is given by the caller (the problem layout, the kernel's
name and KERNEL_VERSION, with casadi's version and the compiler flags), so a cache hit needs
no code generation at all; bump KERNEL_VERSION whenever the generated code changes. Without
a C compiler (or with SKETCHIMO_JIT=0) the kernels run interpreted, with the same results.

A kernel not yet in the cache can be compiled in a background process (`compile_later`)
while the caller goes on with the interpreted kernel: the first edit on a new layout does
not wait for the C compiler, and later edits load the `.so`.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import casadi as ca

from .. import signals
from ..fileio import sha256

KERNEL_VERSION = 2     # bump when the generated kernels change (the cache is shared)
CFLAGS = ("-O1", "-fPIC", "-shared")


def cache_dir() -> Path:
    base = os.environ.get("SKETCHIMO_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "sketchimo")
    return Path(base)


def _compiler() -> str | None:
    if os.environ.get("SKETCHIMO_JIT", "1") == "0":
        return None
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


# Kernels larger than this run interpreted: gcc's time grows faster than the kernel (a spec
# of 400 pins: 31k instructions, 8484 outputs, 8 minutes of -O1; 20000 pins: 43 MB of C,
# over 20 minutes and 3 GB). The largest kernels of the examples and the hand-drawn edits
# of the real clips: 59k instructions, 1260 outputs.
MAX_INSTRUCTIONS = 250_000
MAX_OUTPUTS = 5_000


def _too_big(fn: ca.Function) -> bool:
    """Whether compiling `fn` would cost far more than running it interpreted."""
    try:
        size = fn.n_instructions()
    except RuntimeError:  # not an SX function: its size is not known
        size = 0
    return size > MAX_INSTRUCTIONS or sum(fn.nnz_out(i) for i in range(fn.n_out())) > MAX_OUTPUTS


def cached_path(name: str, key: str) -> Path:
    """Where the shared object of kernel `name` under `key` lives in the cache."""
    digest = sha256(f"{KERNEL_VERSION}|{ca.__version__}|{' '.join(CFLAGS)}|{name}|"
                    f"{key}".encode()).hexdigest()[:24]
    return cache_dir() / f"{name}_{digest}.so"


def load_cached(name: str, key: str) -> ca.Function | None:
    """The cached compiled kernel, or None when it is not built yet (or JIT is off)."""
    if _compiler() is None:
        return None
    target = cached_path(name, key)
    if not target.exists():
        return None
    try:
        return ca.external(name, str(target))
    except RuntimeError:     # unreadable or foreign object: rebuild it
        return None


def compile_function(fn: ca.Function, key: str) -> tuple[ca.Function, bool]:
    """The compiled equivalent of `fn` (cached under `key`) and whether a compiler ran now
    (False when cached or when no compiler is available)."""
    cached = load_cached(fn.name(), key)
    if cached is not None:
        return cached, False
    cc = _compiler()
    if cc is None or _too_big(fn):
        return fn, False
    target = cached_path(fn.name(), key)
    if not _build(fn, cc, target):
        return fn, False
    return ca.external(fn.name(), str(target)), True


def _build(fn: ca.Function, cc: str, target: Path, make_dirs: bool = True) -> bool:
    """Generate C for fn, compile it and move the object into place atomically (into a
    cache folder that still exists unless `make_dirs`)."""
    import subprocess  # only to compile (3-5 ms of every editor process otherwise)
    import tempfile  # likewise (2-4 ms)

    name = fn.name()
    with tempfile.TemporaryDirectory(prefix="sketchimo-jit-") as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        partial = Path(tmp) / "out.so"
        run = subprocess.run([cc, *CFLAGS, str(Path(tmp) / f"{name}.c"), "-o", str(partial),
                              "-lm"], capture_output=True)
        if run.returncode != 0:
            return False
        with signals.deferred():  # a signal here would leave the staged copy behind
            staged = None
            try:
                if make_dirs:
                    target.parent.mkdir(parents=True, exist_ok=True)
                fd, staged = tempfile.mkstemp(dir=target.parent, suffix=".so.tmp")
                os.close(fd)
                shutil.copyfile(partial, staged)
                os.replace(staged, target)  # atomic: parallel workers never load a partial
            except OSError:  # the cache cannot take it (full disk): run uncompiled
                if staged:
                    Path(staged).unlink(missing_ok=True)
                return False
    return True


def compile_later(fn: ca.Function, key: str) -> bool:
    """Start compiling `fn` into the cache in a detached background process (at most one
    per kernel at a time); True when one was started. The caller keeps using `fn`."""
    cc = _compiler()
    if cc is None or _too_big(fn):
        return False
    import subprocess

    target = cached_path(fn.name(), key)
    lock = target.with_suffix(".building")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        if _stale(lock):
            lock.unlink(missing_ok=True)
            return compile_later(fn, key)
        return False
    except OSError:
        return False
    os.close(fd)
    try:
        serialized = fn.serialize()
        proc = subprocess.Popen([sys.executable, "-m", "sketchimo_cli.solve.jit", str(target),
                                 str(lock)], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        proc.stdin.write(serialized.encode())
        proc.stdin.close()
    except (OSError, RuntimeError):
        lock.unlink(missing_ok=True)
        return False
    return True


def _stale(lock: Path, seconds: float = 600.0) -> bool:
    """A build lock older than this belongs to a compiler that died."""
    import time

    try:
        return time.time() - lock.stat().st_mtime > seconds
    except OSError:
        return False


def _background_main(target: str, lock: str) -> int:
    """Entry of the background compiler: a serialized kernel on stdin, built into target.
    SIGTERM, SIGINT or SIGHUP stops it as it stops the CLI: the compiler is killed, and its
    temporary folder and the build lock are removed (exit 128 + signal number)."""
    signals.install()
    try:
        fn = ca.Function.deserialize(sys.stdin.read())
        cc = _compiler()
        ok = cc is not None and _build(fn, cc, Path(target), make_dirs=False)
        return 0 if ok else 1
    except signals.Interrupted as exc:
        return exc.exit_code
    finally:
        Path(lock).unlink(missing_ok=True)


if __name__ == "__main__":
    sys.exit(_background_main(sys.argv[1], sys.argv[2]))
