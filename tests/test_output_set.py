"""Output sets (fileio.output_set): all files of a command appear together or not at all, no
temporary file is ever left, write errors are one OutputError, special files are written in
place."""

from __future__ import annotations

import errno
import os
import shutil
import stat
import subprocess
import sys
import threading

import pytest

from sketchimo_cli import fileio, signals
from sketchimo_cli.errors import InputError
from sketchimo_cli.fileio import OutputError, output_set


def _listing(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


class FaultyOS:
    """`os` as fileio sees it, with the nth call of one function raising an OSError."""

    def __init__(self, name: str, nth: int, code: int):
        self.name, self.nth, self.code, self.calls = name, nth, code, 0

    def __getattr__(self, attr):
        real = getattr(os, attr)
        if attr != self.name:
            return real

        def faulty(*args, **kwargs):
            self.calls += 1
            if self.calls == self.nth:
                raise OSError(self.code, os.strerror(self.code))
            return real(*args, **kwargs)
        return faulty


def test_set_commits_all_files_together(tmp_path):
    with output_set() as out:
        out.add(tmp_path / "a.bvh", "HIERARCHY\n")
        out.add(tmp_path / "b.json", b"{}\n")
        assert not (tmp_path / "a.bvh").exists()  # nothing renamed before the end
    assert _listing(tmp_path) == {"a.bvh": b"HIERARCHY\n", "b.json": b"{}\n"}
    assert not fileio._LIVE


def test_exception_in_block_leaves_nothing(tmp_path):
    (tmp_path / "a.bvh").write_text("old")
    with pytest.raises(RuntimeError), output_set() as out:
        out.add(tmp_path / "a.bvh", "new")
        out.add(tmp_path / "b.json", "{}")
        raise RuntimeError("boom")
    assert _listing(tmp_path) == {"a.bvh": b"old"}


def test_long_legal_name_uses_a_short_temp_name(tmp_path):
    name = "x" * 250 + ".bvh"  # 254 bytes: legal, but '.NAME.XXXXXXXX.tmp' would not be
    with output_set() as out:
        out.add(tmp_path / name, "data")
    assert _listing(tmp_path) == {name: b"data"}


@pytest.mark.parametrize("name, what", [
    ("y" * 256, "file name too long"),
    ("missing/out.bvh", "does not exist"),
    ("", "is a directory"),
])
def test_unwritable_targets_are_one_output_error(tmp_path, name, what):
    with pytest.raises(OutputError, match=what), output_set() as out:
        out.add(tmp_path / "first.json", "{}")
        out.add(tmp_path / name if name else tmp_path, "data")
    assert _listing(tmp_path) == {}
    assert isinstance(OutputError("x", "y"), InputError)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EACCES, errno.EROFS, errno.EIO,
                                  errno.EDQUOT])
@pytest.mark.parametrize("func, nth", [("open", 1), ("open", 2), ("write", 1), ("write", 2),
                                       ("replace", 1), ("replace", 2), ("fchmod", 2)])
def test_a_write_error_at_any_step_leaves_the_previous_state(tmp_path, monkeypatch, func, nth,
                                                             code):
    (tmp_path / "a.bvh").write_text("old a")
    monkeypatch.setattr(fileio, "os", FaultyOS(func, nth, code))
    with pytest.raises(OutputError) as info, output_set() as out:
        out.add(tmp_path / "a.bvh", "new a")
        out.add(tmp_path / "b.json", "new b")
    assert "cannot write" in info.value.one_line()
    assert "\n" not in info.value.one_line()
    assert _listing(tmp_path) == {"a.bvh": b"old a"}
    assert not fileio._LIVE


@pytest.mark.parametrize("phase", ["open", "write", "fchmod", "link", "replace"])
@pytest.mark.parametrize("nth", [1, 2])
def test_a_signal_at_any_step_leaves_the_previous_state_or_the_whole_set(tmp_path, monkeypatch,
                                                                        phase, nth):
    (tmp_path / "a.bvh").write_text("old a")
    calls = {"n": 0}
    real = getattr(os, phase)

    class SignalOS:
        def __getattr__(self, attr):
            if attr != phase:
                return getattr(os, attr)

            def hit(*args, **kwargs):
                result = real(*args, **kwargs)
                calls["n"] += 1
                if calls["n"] == nth:
                    signals._handler(15, None)  # as if SIGTERM arrived right after the call
                return result
            return hit

    monkeypatch.setattr(fileio, "os", SignalOS())
    try:
        with output_set() as out:
            out.add(tmp_path / "a.bvh", "new a")
            out.add(tmp_path / "b.json", "new b")
    except signals.Interrupted as exc:
        assert exc.exit_code == 143
    finally:
        signals._pending.clear()
    fileio.remove_live_temps()  # what the CLI does on a signal
    assert _listing(tmp_path) in ({"a.bvh": b"old a"},
                                  {"a.bvh": b"new a", "b.json": b"new b"})


def test_failed_rename_puts_back_what_it_replaced(tmp_path, monkeypatch):
    (tmp_path / "a.bvh").write_text("old a")
    (tmp_path / "b.json").write_text("old b")
    monkeypatch.setattr(fileio, "os", FaultyOS("replace", 2, errno.EIO))
    with pytest.raises(OutputError), output_set() as out:
        out.add(tmp_path / "a.bvh", "new a")
        out.add(tmp_path / "b.json", "new b")
    assert _listing(tmp_path) == {"a.bvh": b"old a", "b.json": b"old b"}


def test_mode_of_a_replaced_file_is_kept(tmp_path):
    target = tmp_path / "a.bvh"
    target.write_text("old")
    target.chmod(0o640)
    fileio.atomic_write_text(target, "new")
    assert stat.S_IMODE(target.stat().st_mode) == 0o640


def test_same_target_twice_is_refused(tmp_path):
    with pytest.raises(OutputError, match="same file"), output_set() as out:
        out.add(tmp_path / "a.bvh", "1")
        out.add(tmp_path / "." / "a.bvh", "2")
    with pytest.raises(OutputError, match="only one output"), output_set() as out:
        out.add("-", "1")
        out.add("-", "2")
    assert _listing(tmp_path) == {}


def test_fifo_is_written_in_place(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    reader.start()
    with output_set() as out:
        out.add(fifo, "streamed\n")
        out.add(tmp_path / "r.json", "{}")
    reader.join(5)
    assert got == [b"streamed\n"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe", "r.json"]


def test_char_device_is_written_in_place_never_replaced():
    before = os.stat("/dev/null")
    fileio.atomic_write_text("/dev/null", "gone")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_full_device_is_one_error_and_no_file_is_renamed(tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("/dev/full is absent on this system")
    with pytest.raises(OutputError, match="no space left"), output_set() as out:
        out.add(tmp_path / "a.bvh", "new a")
        out.add("/dev/full", "x" * 10000)
    assert _listing(tmp_path) == {}


def test_socket_is_written_in_place(socket_sink):
    path, finish = socket_sink
    fileio.atomic_write_text(path, "to the socket")
    assert finish() == [b"to the socket"]
    assert stat.S_ISSOCK(os.stat(path).st_mode)


def test_stdout_dash(capfdbinary):
    with output_set() as out:
        out.add("-", "to stdout\n")
    assert capfdbinary.readouterr().out == b"to stdout\n"


def test_tiny_tmpfs_disk_full(tmp_path):
    """A real full disk: a 64 KiB tmpfs (needs root; skipped otherwise)."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    if os.system(f"mount -t tmpfs -o size=64k tmpfs {mnt} 2>/dev/null") != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        (mnt / "keep.txt").write_text("kept")
        with pytest.raises(OutputError, match="no space left"), output_set() as out:
            out.add(mnt / "small.json", "{}")
            out.add(mnt / "big.bvh", "0" * 200_000)
        assert _listing(mnt) == {"keep.txt": b"kept"}
    finally:
        os.system(f"umount {mnt}")


@pytest.mark.parametrize("size", [0, 1, 1000, fileio.BUILTIN_SHA_BYTES,
                                  fileio.BUILTIN_SHA_BYTES + 1, 3 << 20])
def test_input_digests_are_hashlibs_built_in_or_openssl(tmp_path, size, monkeypatch):
    """Inputs hashed without OpenSSL up to BUILTIN_SHA_BYTES (in all, in a process) and with
    it beyond give hashlib.sha256's digests, whole or in chunks."""
    import hashlib

    monkeypatch.setattr(fileio, "_builtin_hashed", 0)

    data = os.urandom(size)
    path = tmp_path / "clip.bvh"
    path.write_bytes(data)
    want = hashlib.sha256(data).hexdigest()
    assert fileio.input_sha256(path) == want
    assert fileio.sha256(data).hexdigest() == want
    chunked = fileio.sha256(size=size)
    for i in range(0, size, 4096):
        chunked.update(data[i:i + 4096])
    assert chunked.hexdigest() == want


def test_a_process_hashes_its_first_megabyte_built_in_then_with_openssl(monkeypatch):
    """OpenSSL's load (3-8 ms) pays off once a process has hashed about a megabyte (a batch
    of small jobs: 32 x 300 KB took ~30 ms more built-in): the count is per process."""
    monkeypatch.setattr(fileio, "_builtin_hashed", 0)
    if fileio._builtin_sha256 is None:
        pytest.skip("this Python has no built-in _sha256/_sha2")
    kinds = [type(fileio.sha256(b"x" * 300_000)).__name__ for _ in range(4)]
    assert kinds[:3] == [fileio._builtin_sha256().__class__.__name__] * 3
    assert kinds[3] == "HASH"  # hashlib's OpenSSL object


def test_a_file_system_without_unnamed_files_gets_named_temporary_files(tmp_path, monkeypatch):
    """Where O_TMPFILE is refused (a file system without it, an older kernel), each file is
    staged under a short temporary name beside its target, as before."""
    real_open = os.open
    seen = []

    def no_tmpfile(path, flags, *rest, **kwargs):
        if flags & getattr(os, "O_TMPFILE", 0) == getattr(os, "O_TMPFILE", -1):
            raise OSError(errno.EOPNOTSUPP, "Operation not supported")
        fd = real_open(path, flags, *rest, **kwargs)
        if os.path.basename(str(path)).startswith(".sketchimo-"):
            seen.append(os.path.basename(str(path)))
        return fd

    monkeypatch.setattr(os, "open", no_tmpfile)
    (tmp_path / "a.bvh").write_text("old a")
    with output_set() as out:
        out.add(tmp_path / "a.bvh", "new a")
        out.add(tmp_path / "b.json", "new b")
    assert _listing(tmp_path) == {"a.bvh": b"new a", "b.json": b"new b"}
    assert len(seen) == 2 and not fileio._LIVE and not fileio._LIVE_FDS


def test_only_files_a_later_rename_could_undo_are_backed_up(tmp_path, monkeypatch):
    """A replaced file is hard-linked aside until the set is in, to be put back if a later
    rename fails; the last file has no later rename, so it gets no such link (one link less
    that a SIGKILL could leave behind, and its unlink, ~1 ms for a file written long ago)."""
    backed_up = []
    real = fileio._backup

    def recording(target):
        backed_up.append(os.path.basename(target))
        return real(target)

    monkeypatch.setattr(fileio, "_backup", recording)
    for name in ("a.bvh", "b.json", "c.html"):
        (tmp_path / name).write_text("old")
    with output_set() as out:
        for name in ("a.bvh", "b.json", "c.html"):
            out.add(tmp_path / name, "new " + name)
    assert backed_up == ["a.bvh", "b.json"]
    assert _listing(tmp_path) == {n: b"new " + n.encode() for n in ("a.bvh", "b.json", "c.html")}
    with output_set() as out:
        out.add(tmp_path / "a.bvh", "alone")
    assert backed_up == ["a.bvh", "b.json"]


def test_a_failed_later_rename_names_the_file_that_failed(tmp_path, monkeypatch):
    """The error names the file whose commit failed, not the first file put back (the loop
    that undid the earlier renames rebound the name; found by the faults2 probe: a deleted
    --svg-dir folder was reported as 'edited.bvh: cannot write')."""
    (tmp_path / "a.bvh").write_text("old a")
    monkeypatch.setattr(fileio, "os", FaultyOS("replace", 3, errno.ENOENT))
    with pytest.raises(OutputError) as info, output_set() as out:
        out.add(tmp_path / "a.bvh", "new a")
        out.add(tmp_path / "b.json", "new b")
        out.add(tmp_path / "c.svg", "new c")
    assert info.value.one_line().startswith(f"{tmp_path / 'c.svg'}: cannot write")
    assert _listing(tmp_path) == {"a.bvh": b"old a"}


class NoLinksOS:
    """`os` on a file system without hard links or O_TMPFILE (exFAT, FAT: link() is EPERM),
    where renaming a file over `fail_at` fails (its folder is gone)."""

    def __init__(self, fail_at: str | None):
        self.fail_at = fail_at

    def __getattr__(self, attr):
        if attr == "link":
            def link(*args, **kwargs):
                raise OSError(errno.EPERM, os.strerror(errno.EPERM))
            return link
        if attr == "open":
            def no_tmpfile(path, flags, *rest, **kwargs):
                if flags & os.O_TMPFILE == os.O_TMPFILE:
                    raise OSError(errno.EOPNOTSUPP, os.strerror(errno.EOPNOTSUPP))
                return os.open(path, flags, *rest, **kwargs)
            return no_tmpfile
        if attr == "replace":
            def replace(src, dst):
                if self.fail_at is not None and os.fspath(dst) == self.fail_at:
                    raise OSError(errno.ENOENT, os.strerror(errno.ENOENT))
                return os.replace(src, dst)
            return replace
        return getattr(os, attr)


@pytest.mark.skipif(not hasattr(os, "O_TMPFILE"), reason="Linux only (O_TMPFILE)")
def test_without_hard_links_a_failed_commit_puts_the_previous_files_back(tmp_path,
                                                                        monkeypatch):
    """Where no backup link can be made, the replaced file is renamed aside instead: a later
    failure puts it back (it deleted the files already renamed, so on exFAT the previous BVH
    and report were lost when the --svg-dir folder was gone at the commit; faults2 probe)."""
    for name in ("a.bvh", "b.json", "c.svg"):
        (tmp_path / name).write_text("old " + name)
    monkeypatch.setattr(fileio, "os", NoLinksOS(str(tmp_path / "c.svg")))
    with pytest.raises(OutputError) as info, output_set() as out:
        for name in ("a.bvh", "b.json", "c.svg"):
            out.add(tmp_path / name, "new " + name)
    assert _listing(tmp_path) == {n: b"old " + n.encode() for n in ("a.bvh", "b.json", "c.svg")}
    assert "c.svg: cannot write" in info.value.one_line()
    assert not fileio._LIVE
    monkeypatch.setattr(fileio, "os", NoLinksOS(None))
    with output_set() as out:  # and with nothing failing, the new set, no file left aside
        for name in ("a.bvh", "b.json", "c.svg"):
            out.add(tmp_path / name, "new " + name)
    assert _listing(tmp_path) == {n: b"new " + n.encode() for n in ("a.bvh", "b.json", "c.svg")}


def _without_capabilities() -> list[str] | None:
    """A command prefix under which root's permission checks apply (no capabilities)."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        return None
    prefix = ["setpriv", "--bounding-set=-all", "--inh-caps=-all"]
    ok = subprocess.run(prefix + ["true"], capture_output=True).returncode == 0
    return prefix if ok else None


def test_a_folder_that_can_be_written_but_not_listed_takes_the_set(tmp_path):
    """A drop-box folder (-wx: files can be made, not listed) takes the set: the commit
    opened the folder to read (O_RDONLY) to link the unnamed files, so every command
    failed there 'cannot write: Permission denied' (named temporary files worked;
    faults2 probe)."""
    prefix = _without_capabilities()
    if prefix is None:
        pytest.skip("root, and no setpriv to run without capabilities")
    drop = tmp_path / "drop"
    drop.mkdir()
    if prefix:  # root without capabilities is 'others' of a folder it does not own
        os.chown(drop, 65534, 65534)
    drop.chmod(0o333)
    files = [(str(drop / "a.bvh"), "new a"), (str(drop / "b.json"), "new b")]
    script = f"from sketchimo_cli import fileio; fileio.write_files({files!r})"
    try:
        proc = subprocess.run(prefix + [sys.executable, "-c", script], capture_output=True,
                              text=True, timeout=60)
    finally:
        drop.chmod(0o755)
    assert proc.returncode == 0, proc.stderr
    assert _listing(drop) == {"a.bvh": b"new a", "b.json": b"new b"}


def test_a_committed_set_removes_nothing_after_its_renames(tmp_path, monkeypatch):
    """Once every file is renamed in, no temporary name is unlinked again (the clean-up after
    the commit tried each renamed name once more: ENOENT, one call per file)."""
    unlinked = []
    real = os.unlink
    monkeypatch.setattr(os, "unlink", lambda path, *a, **k: (unlinked.append(path),
                                                             real(path, *a, **k))[1])
    with output_set() as out:
        out.add(tmp_path / "a.bvh", "new a")
        out.add(tmp_path / "b.json", "new b")
    assert unlinked == [] and _listing(tmp_path) == {"a.bvh": b"new a", "b.json": b"new b"}
