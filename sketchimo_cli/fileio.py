"""Output sets: every file a command (or a batch job) writes is staged in a temporary file
beside its target and renamed only when all of them are complete, so a failure or a signal
leaves the previous state or the whole set, never part of it. Where the file system allows
(Linux O_TMPFILE), the temporary file has no name until the commit links it, microseconds
before its rename: even a SIGKILL or a crash while the files are written leaves none behind.

    with output_set() as out:
        out.add("edited.bvh", bvh_text)
        out.add("report.json", report_text)    # '-' is stdout
    # both renamed here; on any exception neither exists and no temporary file is left

An existing FIFO, character device or socket is written in place (never replaced); `-`
means stdout. Write errors become `OutputError` (an InputError: one line, exit 2).
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from . import signals
from .errors import InputError

# BVH and spec text is decoded so every byte survives a read-write round trip unchanged.
TEXT_ENCODING = "utf-8"
TEXT_ERRORS = "surrogateescape"
STDOUT = "-"
TEMP_PREFIX = ".sketchimo-"
TEMP_SUFFIX = ".tmp"

# A clip or spec that is not a regular file (a pipe, a device, stdin) is read up to this.
MAX_STREAM_INPUT = 256 << 20
# A regular file is read whole up to this (a 20 GB sparse file would fill the memory); past
# BIG_FILE bytes its first _CHUNK is looked at first, so a file of zeros is refused unread.
MAX_FILE_INPUT = 2 << 30
BIG_FILE = 64 << 20
_CHUNK = 1 << 20

# Temporary files of this process not yet renamed or removed (the CLI removes what is left
# when a run stops on a signal, whatever was running).
_LIVE: set[str] = set()
_LIVE_FDS: set[int] = set()  # ... and those without a name yet (O_TMPFILE), by descriptor
# SHA-256 of each stdin/pipe/device input read by this run, by the name it was given.
_STREAM_DIGESTS: dict[str, str] = {}

try:  # CPython's own SHA-256 (as the stdlib's random takes its sha512): hashlib loads OpenSSL
    from _sha256 import sha256 as _builtin_sha256
except ImportError:
    try:  # its name from Python 3.12
        from _sha2 import sha256 as _builtin_sha256
    except ImportError:
        _builtin_sha256 = None
# Up to this many bytes hashed in a process, the built-in SHA-256 costs less than loading
# OpenSSL (3-8 ms of CPU), which hashes five times as fast: a 2 MB clip takes 7 ms built-in,
# 1.3 ms with OpenSSL. Counted over the process (a batch of 32 small jobs hashes ~10 MB).
BUILTIN_SHA_BYTES = 1 << 20
_builtin_hashed = 0


def sha256(data: bytes = b"", size: int = 0):
    """A SHA-256 hash object of `data` (and of about `size` bytes more to come), the same
    digests as hashlib.sha256: built-in while this process has hashed little, OpenSSL's
    after (BUILTIN_SHA_BYTES)."""
    global _builtin_hashed
    if _builtin_sha256 is not None and \
            _builtin_hashed + len(data) + size <= BUILTIN_SHA_BYTES:
        _builtin_hashed += len(data) + size
        return _builtin_sha256(data)
    import hashlib

    return hashlib.sha256(data)


class OutputError(InputError):
    """An output that cannot be written (disk full, read-only, name too long, ...)."""


@dataclass
class _Staged:
    target: str      # the path as the user gave it (used in messages)
    temp: str | None  # the complete temporary file, named (None: unnamed, or a stream)
    data: bytes | None = None  # the bytes for a stream target (stdout, FIFO, device)
    path: str = ""   # the file the rename replaces (a symlink's target), else `target`
    fd: int | None = None  # the complete temporary file, unnamed (O_TMPFILE) until commit

    @property
    def stream(self) -> bool:
        return self.temp is None and self.fd is None


class OutputSet:
    """Files staged with `add`, renamed together by `commit`, or all removed by `abort`."""

    def __init__(self) -> None:
        self._staged: list[_Staged] = []
        self._keys: set[str] = set()

    def add(self, path: str | os.PathLike, data: bytes | str) -> None:
        """Stage `data` (text is encoded byte-exact) for `path`; written out now, renamed at
        commit. Raises OutputError when it cannot be written."""
        raw = data.encode(TEXT_ENCODING, TEXT_ERRORS) if isinstance(data, str) else bytes(data)
        name = os.fspath(path)
        key = STDOUT if name == STDOUT else resolved_output(name)
        if key in self._keys:
            raise OutputError(name, "two outputs would be the same file"
                              if name != STDOUT else "only one output can be '-' (stdout)")
        self._keys.add(key)
        if name == STDOUT or _is_stream(name):
            self._staged.append(_Staged(name, None, raw))
            return
        # a symlink is written through, the link kept (`-o /dev/stdout > file` replaced the
        # /dev/stdout link itself with a regular file, and the file stayed empty)
        real = symlink_target(name) if os.path.islink(name) else name
        _check_target(real, name)
        try:
            temp = _write_temp(real, raw)
        except OutputError as exc:  # named as the user gave it
            if real == name:
                raise
            raise OutputError(name, exc.message) from None
        if isinstance(temp, int):
            self._staged.append(_Staged(name, None, path=real, fd=temp))
        else:
            self._staged.append(_Staged(name, temp, path=real))

    @property
    def targets(self) -> list[str]:
        return [s.target for s in self._staged]

    def commit(self, then: Callable[[], None] | None = None) -> None:
        """Write the streams, then rename every staged file over its target (signals are
        held until the renames are done, and `then`, the caller's record of them, has run;
        a failed rename puts back what was replaced)."""
        try:
            signals.raise_pending()  # a signal whose exception was lost: nothing lands
            for item in self._staged:
                if item.stream:
                    _write_stream(item.target, item.data or b"")
            with signals.deferred():
                self._rename_all()
                self._staged = []  # all renamed: no temporary name is left for abort
                if then is not None:
                    then()
        finally:
            self.abort()

    def abort(self) -> None:
        """Remove every staged temporary file (the targets are left as they were)."""
        for item in self._staged:
            if item.temp is not None:
                _discard(item.temp)
            if item.fd is not None:
                _close_unnamed(item.fd)
        self._staged = []

    def _rename_all(self) -> None:
        done: list[tuple[_Staged, str | None]] = []
        files = [s for s in self._staged if not s.stream]
        item = None
        try:
            for k, item in enumerate(files):
                if item.fd is not None:
                    item.temp = _name_unnamed(item.fd, item.path)
                    item.fd = None
                # the last rename is never undone (nothing after it can fail): no backup
                backup, moved = _backup(item.path) if k < len(files) - 1 else (None, False)
                try:
                    os.replace(item.temp, item.path)
                except BaseException:
                    if backup and moved:  # moved aside: put it back at once
                        _put_back(backup, item.path)
                    elif backup:  # a link: the target is still the previous file
                        _discard(backup)
                    raise
                _LIVE.discard(item.temp)
                done.append((item, backup))
        except OSError as exc:
            failed = item  # (the loop below rebinds `item`)
            for item, backup in reversed(done):  # put the previous state back
                if backup:
                    _put_back(backup, item.path)
                else:
                    with contextlib.suppress(OSError):
                        Path(item.path).unlink(missing_ok=True)
            raise _output_error(failed.target, exc) from None
        for _item, backup in done:
            if backup:
                _discard(backup)


@contextlib.contextmanager
def output_set() -> Iterator[OutputSet]:
    """An OutputSet committed when the block ends normally, aborted on any exception."""
    out = OutputSet()
    try:
        yield out
    except BaseException:
        out.abort()
        raise
    out.commit()


CWD_GONE = "the working folder no longer exists (deleted?): a relative path has nowhere to go"


def overwritten_input(path: str | os.PathLike, inputs: list) -> str | None:
    """The input (of `inputs`, paths) that writing `path` would replace, through any name
    (a symlink, a hard link, ../), or None."""
    try:
        target = os.stat(path)
    except (OSError, ValueError):
        return None
    for src in inputs:
        try:
            if src is not None and os.path.samestat(target, os.stat(src)):
                return os.fspath(src)
        except (OSError, ValueError):
            continue
    return None


def working_folder_gone() -> bool:
    """Whether the current working folder was deleted (relative paths cannot resolve)."""
    try:
        os.getcwd()
    except FileNotFoundError:
        return True
    return False


def resolved_output(name: str) -> str:
    """os.path.realpath of an output, or OutputError naming it when the working folder was
    deleted (realpath's os.getcwd() raised a FileNotFoundError that named no file)."""
    try:
        return os.path.realpath(name)
    except FileNotFoundError:
        raise OutputError(name, f"cannot write: {CWD_GONE}") from None


def write_files(files: list[tuple[str, str | bytes]],
                then: Callable[[], None] | None = None) -> None:
    """Write a job's files as one set: all of them, or on any failure or signal none (the
    previous files kept); `-` is stdout. `then` runs right after the renames, before a
    signal held during them is raised (so the caller can record that they happened).
    Raises OutputError."""
    out = OutputSet()
    try:
        for path, text in files:
            out.add(path, text)
    except BaseException:
        out.abort()
        raise
    out.commit(then)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write one file as a set of one (temp file beside it, then a rename)."""
    with output_set() as out:
        out.add(path, data)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write text (already holding its line endings) atomically, byte-exact for odd names."""
    atomic_write_bytes(path, text.encode(TEXT_ENCODING, TEXT_ERRORS))


def read_input(path: str | os.PathLike, what: str, error: type[InputError] = InputError,
               limit: int | None = None) -> bytes:
    """The bytes of an input file (`-`: stdin). A pipe, device or socket is read only up to
    `limit` bytes (default MAX_STREAM_INPUT), and one holding NUL bytes is refused at once
    (`/dev/zero`)."""
    name = os.fspath(path)
    limit = MAX_STREAM_INPUT if limit is None else limit
    if name == STDOUT:
        if name in _STREAM_DIGESTS:
            raise error(name, "stdin is already read by another input (only one can be '-')")
        try:
            return _digested(name, _read_stream(sys.stdin.buffer, "stdin", what, error, limit))
        except (OSError, AttributeError) as exc:  # closed (`<&-`), or not readable
            reason = getattr(exc, "strerror", None) or "stdin is closed"
            raise error(name, f"cannot read stdin: {reason}") from None
    try:
        mode = os.stat(name).st_mode
        if stat.S_ISDIR(mode):
            raise error(name, f"is a directory, not {what}")
        if stat.S_ISREG(mode):
            with open(name, "rb") as fh:
                _check_file_size(fh.fileno(), name, what, error)
                return fh.read()
        with open(name, "rb") as fh:
            return _digested(name, _read_stream(fh, name, what, error, limit))
    except FileNotFoundError:
        gone = not os.path.isabs(name) and working_folder_gone()
        raise error(name, f"no such file ({CWD_GONE})" if gone else "no such file") from None
    except OSError as exc:
        raise error(name, f"cannot read: {exc.strerror or exc}") from None
    except ValueError:  # a NUL byte in the name
        raise error(name.replace("\0", "\\0"), "a file name cannot hold a NUL byte") from None


def input_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of an input as it was read (stdin and pipes can be read only once)."""
    name = os.fspath(path)
    if name in _STREAM_DIGESTS:
        return _STREAM_DIGESTS[name]
    with open(name, "rb") as fh:
        digest = sha256(size=os.fstat(fh.fileno()).st_size)
        while chunk := fh.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def forget_inputs() -> None:
    """Forget which streams were read (a new command run starts)."""
    _STREAM_DIGESTS.clear()


def _digested(name: str, data: bytes) -> bytes:
    _STREAM_DIGESTS[name] = sha256(data).hexdigest()
    return data


def _check_file_size(fd: int, name: str, what: str, error: type[InputError]) -> None:
    """Refuse a regular file over MAX_FILE_INPUT, or a big one whose start holds a NUL byte,
    before it is read."""
    size = os.fstat(fd).st_size
    if size > MAX_FILE_INPUT:
        raise error(name, f"{size / (1 << 30):.1f} GiB: more than the {MAX_FILE_INPUT >> 30} "
                    f"GiB a file can be, not {what}")
    if size > BIG_FILE and b"\0" in os.pread(fd, _CHUNK, 0):
        raise error(name, f"binary data (a NUL byte), not {what}")


def _read_stream(fh, name: str, what: str, error: type[InputError], limit: int) -> bytes:
    chunks: list[bytes] = []
    size = 0
    while chunk := fh.read(_CHUNK):
        if b"\0" in chunk:
            raise error(name, f"binary data (a NUL byte), not {what}")
        chunks.append(chunk)
        size += len(chunk)
        if size > limit:
            raise error(name, f"more than {limit >> 20} MiB from a stream, not {what}")
    return b"".join(chunks)


def remove_live_temps() -> None:
    """Remove every temporary file this process still holds (after a signal)."""
    for temp in list(_LIVE):
        _discard(temp)
    for fd in list(_LIVE_FDS):
        _close_unnamed(fd)


def _is_stream(path: str) -> bool:
    """An existing FIFO, character device or socket: written in place, never replaced."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return stat.S_ISFIFO(mode) or stat.S_ISCHR(mode) or stat.S_ISSOCK(mode)


def symlink_target(name: str) -> str:
    """The file a symlink output is written to; OutputError for a loop of links (the rename
    replaced the looping link itself with a regular file)."""
    try:
        os.stat(name)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _output_error(name, exc) from None
    return os.path.realpath(name)


def _check_target(path: str, shown: str | None = None) -> None:
    """Refuse up front what a rename would fail on, so a set fails before any rename
    (`shown`: the name the user gave, when `path` is what a symlink points to)."""
    shown = path if shown is None else shown
    parent = os.path.dirname(path) or "."
    base = os.path.basename(path)
    if not base or os.path.isdir(path):
        raise OutputError(shown, "is a directory, not a file to write")
    if not os.path.isdir(parent):
        raise OutputError(shown, f"output folder '{parent}' does not exist")
    problem = name_too_long(path)
    if problem:
        raise OutputError(shown, problem)


def name_too_long(path: str | os.PathLike) -> str | None:
    """What is wrong when the file name is over its folder's NAME_MAX, else None."""
    parent = os.path.dirname(os.fspath(path)) or "."
    size = len(os.fsencode(os.path.basename(os.fspath(path))))
    try:
        name_max = os.pathconf(parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    if size > name_max:
        return f"file name too long ({size} bytes, the file system allows {name_max})"
    return None


def _temp_name(target: str) -> str:
    """A short unique name beside the target (fits any NAME_MAX whatever the target's)."""
    parent = os.path.dirname(target)
    return os.path.join(parent, f"{TEMP_PREFIX}{os.urandom(4).hex()}{TEMP_SUFFIX}")


def _write_temp(target: str, data: bytes) -> str | int:
    """The complete temporary file for `target`: unnamed where the file system allows (its
    file descriptor), else named beside the target (its path)."""
    fd = _write_unnamed(target, data)
    if fd is not None:
        return fd
    temp = _temp_name(target)
    _LIVE.add(temp)  # registered before it exists: a signal at any point finds it
    try:
        fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            _write_fd(fd, data)
            os.fchmod(fd, _final_mode(target))
        finally:
            os.close(fd)
    except OSError as exc:
        _discard(temp)
        raise _output_error(target, exc) from None
    except BaseException:
        _discard(temp)
        raise
    return temp


_unnamed_works: bool | None = None  # O_TMPFILE and /proc/self/fd: known at the first use
_NO_UNNAMED = {errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL}  # this file system: no O_TMPFILE
_DIR_FD_FLAGS = getattr(os, "O_PATH", os.O_RDONLY) | os.O_DIRECTORY


def _write_unnamed(target: str, data: bytes) -> int | None:
    """An unnamed file in the target's folder holding `data`, open (O_TMPFILE, linked at
    commit through /proc/self/fd), or None where that cannot be (another system, a file
    system without O_TMPFILE: written named instead)."""
    global _unnamed_works
    flag = getattr(os, "O_TMPFILE", 0)
    if _unnamed_works is None:
        _unnamed_works = bool(flag) and os.path.isdir("/proc/self/fd")
    if not _unnamed_works:
        return None
    with signals.deferred():  # registered as soon as it exists: a signal finds it
        try:
            fd = os.open(os.path.dirname(target) or ".", flag | os.O_WRONLY, 0o600)
        except OSError as exc:
            if exc.errno in _NO_UNNAMED:
                return None
            raise _output_error(target, exc) from None
        _LIVE_FDS.add(fd)
    try:
        _write_fd(fd, data)
        os.fchmod(fd, _final_mode(target))
    except OSError as exc:
        _close_unnamed(fd)
        raise _output_error(target, exc) from None
    except BaseException:
        _close_unnamed(fd)
        raise
    return fd


def _name_unnamed(fd: int, target: str) -> str:
    """Give the unnamed file `fd` a temporary name beside its target (it is renamed over the
    target next), and close it."""
    temp = _temp_name(target)
    _LIVE.add(temp)
    try:  # linkat(AT_SYMLINK_FOLLOW): os.link calls it only with a dir_fd (else link());
        # O_PATH: a folder we may write but not list (-wx, a drop box) opens as well
        folder = os.open(os.path.dirname(temp) or ".", _DIR_FD_FLAGS)
        try:
            os.link(f"/proc/self/fd/{fd}", os.path.basename(temp), dst_dir_fd=folder)
        finally:
            os.close(folder)
    except OSError:
        _LIVE.discard(temp)
        raise
    finally:
        _close_unnamed(fd)
    return temp


def _close_unnamed(fd: int) -> None:
    """Close an unnamed temporary file (it is gone with its last descriptor)."""
    if fd in _LIVE_FDS:
        _LIVE_FDS.discard(fd)
        with contextlib.suppress(OSError):
            os.close(fd)


def _backup(target: str) -> tuple[str | None, bool]:
    """Keep the file about to be replaced, so a failed commit can put it back: a hard link
    beside it, or where links do not work (exFAT, FAT, some FUSE file systems; a tmpfs out
    of inodes) the file itself renamed aside (then True). (None, False) for a new file."""
    if not os.path.isfile(target):
        return None, False
    backup = _temp_name(target)
    _LIVE.add(backup)
    try:
        os.link(target, backup)
        return backup, False
    except OSError:
        pass
    try:  # the target is missing for the microseconds until the new file is renamed in
        os.replace(target, backup)
    except OSError:
        _LIVE.discard(backup)
        raise
    return backup, True


def _put_back(backup: str, target: str) -> None:
    """Rename a kept previous file over its target again (best effort: the error that
    stopped the commit is the one reported)."""
    with contextlib.suppress(OSError):
        os.replace(backup, target)
    _LIVE.discard(backup)


def write_stdout(data: bytes | str) -> None:
    """All of `data` on stdout after what was printed before, or OutputError."""
    raw = data.encode(TEXT_ENCODING, TEXT_ERRORS) if isinstance(data, str) else data
    _write_stream(STDOUT, raw)


def _write_stream(target: str, data: bytes) -> None:
    try:
        if target == STDOUT:
            sys.stdout.flush()
            _write_all(sys.stdout.buffer, data)
        elif stat.S_ISSOCK(os.stat(target).st_mode):
            import socket  # only a socket output needs it (start-up, issue 16)

            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
                sock.connect(target)
                sock.sendall(data)
        else:  # FIFO or device: in place, no truncation or rename
            fd = os.open(target, os.O_WRONLY)
            try:
                _write_fd(fd, data)
            finally:
                os.close(fd)
    except OSError as exc:
        raise _output_error("stdout" if target == STDOUT else target, exc) from None


def _write_all(stream, data: bytes) -> None:
    """Every byte to a binary stream: to its file descriptor when it has one (a buffered
    writer returns quietly from a large write a closing pipe took only part of)."""
    stream.flush()
    try:
        fd = stream.fileno()
    except (OSError, ValueError):  # not a file (a stream captured in memory)
        stream.write(data)
        stream.flush()
        return
    _write_fd(fd, data)


def _write_fd(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


# what a write to a full, closed or broken stdout raises (click.echo: with no file name)
_STREAM_WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EBADF, errno.EIO,
                        errno.EPIPE}


def stdout_write_error(exc: OSError) -> OutputError | None:
    """The OutputError of a printed line stdout did not take, or None for another error."""
    if exc.filename is None and exc.errno in _STREAM_WRITE_ERRNOS:
        return _output_error("stdout", exc)
    return None


def _discard(temp: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(temp)
    _LIVE.discard(temp)


def _output_error(target: str, exc: OSError) -> OutputError:
    reason = exc.strerror or str(exc)
    if exc.errno == errno.ENOSPC:
        reason = "no space left on the device"
    return OutputError(target, f"cannot write: {reason}")


def _final_mode(target: str) -> int:
    """The replaced file's mode, or 0666 less the umask for a new file."""
    try:
        return os.stat(target).st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask
