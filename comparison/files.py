"""Files written so that a reader sees the old one or the whole new one, and content digests.

Every output (store records, CSV, Markdown, HTML, figures) goes through :func:`write_atomic`:
temporary file beside the target (named after host and process), fsync, ``os.replace``, fsync
of the directory.  :func:`remove_abandoned_temporaries` tidies up after killed writers.
:func:`digest` is the one content hash (sha256 of canonical JSON) behind every cache key.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import os
import re
import socket
import stat
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

STALE_TMP_AGE_S = 3600.0
"""A temporary file older than this [s] is abandoned whoever wrote it (a record is written in
milliseconds); younger ones are removed only if their writer, on this host, is dead."""
_TMP_SEP = "~"
_TMP_SUFFIX = ".tmp"
_TMP_NAME = re.compile(r"\.(?P<target>.+)~(?P<host>[^~/]+)~(?P<pid>[0-9]+)~[A-Za-z0-9_]+\.tmp")
"""The exact shape of :func:`write_atomic`'s temporary names: ``.<target>~<host>~<pid>~<random>.tmp``
(the random part is :func:`tempfile.mkstemp`'s)."""
OUTPUT_TARGETS = r"[\w.-]+\.(csv|md|html|png|svg|pdf|json|txt|gif|mp4)"
"""Names of the files the commands write into ``--out`` (tables, reports, figures)."""


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and no whitespace: equal data, equal text."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


def digest(obj: Any) -> str:
    """sha256 hex of :func:`canonical_json` of ``obj``: equal data, equal digest."""
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one.

    The bytes go to a temporary file beside ``path`` (named after this host and process, so
    :func:`remove_abandoned_temporaries` can tell an abandoned one from one being written), are
    fsynced, and the file is renamed over ``path``; the directory is then fsynced so the
    rename itself survives a power cut.  A process killed at any point leaves either the old
    file or the new one, plus at most one stray temporary file.
    """
    path = Path(path)
    prefix = f".{path.name}{_TMP_SEP}{socket.gethostname()}{_TMP_SEP}{os.getpid()}{_TMP_SEP}"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=prefix, suffix=_TMP_SUFFIX)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        # mkstemp creates 0600; a record is as readable as any other file the user writes.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_directory(path.parent)


@contextmanager
def atomic_text(path: Path) -> Iterator[io.StringIO]:
    """Collect a text file in memory; on leaving the block write it with :func:`write_atomic`.

    For the CSV, Markdown and HTML outputs: a kill mid-write then leaves the old file, never a
    truncated one.  ``newline=""`` keeps the csv module's own line terminators.
    """
    buffer = io.StringIO(newline="")
    yield buffer
    write_atomic(Path(path), buffer.getvalue().encode("utf-8"))


def _fsync_directory(directory: Path) -> None:
    # POSIX only: Windows cannot open a directory, and its rename is journalled anyway.
    if os.name != "posix":
        return
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError:
        # Some network and FUSE filesystems refuse a directory fsync; the rename is still
        # atomic there, only its durability across a power cut is up to the server.
        pass
    finally:
        os.close(fd)


def _is_abandoned(tmp: Path, host: str, pid: str, now: float) -> bool:
    """True if no live writer can still rename this temporary file (one of ours by its name)."""
    try:
        age = now - tmp.stat().st_mtime
    except FileNotFoundError:  # its writer renamed it meanwhile
        return False
    if age > STALE_TMP_AGE_S:
        return True
    if host != socket.gethostname() or os.name != "posix":
        # Another host's writer (shared filesystem) cannot be asked: only age can tell.
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except (ValueError, PermissionError):  # PermissionError: alive, another user's
        return False
    return False


def remove_abandoned_temporaries(directory: Path, targets: str) -> int:
    """Remove the temporary files that killed writers of this tool left in ``directory``.

    Only names of exactly :func:`write_atomic`'s shape whose target matches ``targets`` are
    considered (a user's ``.notes.tmp`` in a shared directory is never touched), and of those
    only the ones no live writer can still rename.

    Parameters
    ----------
    directory : path-like
    targets : str
        Regular expression the whole target name must match, e.g. ``[0-9a-f]{64}\\.(json|npz)``.

    Returns
    -------
    int
        Number of files removed.
    """
    now = time.time()
    target = re.compile(targets)
    removed = 0
    for tmp in Path(directory).glob(f".*{_TMP_SUFFIX}"):
        match = _TMP_NAME.fullmatch(tmp.name)
        if match is None or not target.fullmatch(match["target"]) or not tmp.is_file():
            continue
        if _is_abandoned(tmp, match["host"], match["pid"], now):
            tmp.unlink(missing_ok=True)
            removed += 1
    return removed


@contextmanager
def written_privately(path: Path) -> Iterator[Path]:
    """A scratch file for a writer that takes a file name (Pillow, ffmpeg, Exudyn), then the
    result replaces ``path`` atomically.

    The writer writes into a private temporary directory (same file name, so a writer that
    reads the format from the suffix sees it); on leaving the block normally the bytes go to
    ``path`` through :func:`write_atomic`: a link at ``path`` is replaced, never followed, and a
    writer stopped halfway (an exception, a Ctrl-C) leaves the old file whole.

    Yields
    ------
    pathlib.Path
        Where the writer writes.
    """
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="spacer-xcheck-") as scratch:
        scratch_path = Path(scratch) / path.name
        yield scratch_path
        if scratch_path.exists():
            write_atomic(path, scratch_path.read_bytes())


def probe_target(path: Path) -> None:
    """Check that ``path`` can be (re)written by :func:`write_atomic`: its directory is created
    and writable, and ``path`` is not a directory (a link or a file there is replaced).

    Raises
    ------
    OSError
        With ``filename`` set to ``path`` and ``strerror`` saying why.
    """
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        raise OSError(errno.EISDIR, "is a directory, so the file cannot be written there",
                      str(path))
    locked = locked_reason(path)
    if locked:
        raise OSError(errno.EPERM, locked, str(path))
    try:
        probe_writable(path.parent)
    except OSError as exc:
        raise OSError(exc.errno, f"its directory cannot be written ({exc.strerror})",
                      str(path)) from None


_FS_IOC_GETFLAGS = 0x80086601
"""Linux ioctl reading an inode's attribute flags (``lsattr``)."""
_FS_IMMUTABLE_FL, _FS_APPEND_FL = 0x10, 0x20


def locked_reason(path: Path) -> str | None:
    """Why no rename can replace the file at ``path`` (immutable or append-only, ``chattr +i``/
    ``+a``: not even root's), or None.  A file system without these flags answers None."""
    import fcntl
    import struct

    path = Path(path)
    if path.is_symlink() or not path.is_file():
        return None
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        flags = struct.unpack("l", fcntl.ioctl(fd, _FS_IOC_GETFLAGS, struct.pack("l", 0)))[0]
    except OSError:                  # no such flags here (tmpfs, overlay, NFS, ...)
        return None
    finally:
        os.close(fd)
    if flags & _FS_IMMUTABLE_FL:
        return "is immutable (chattr +i), so it cannot be replaced"
    if flags & _FS_APPEND_FL:
        return "is append-only (chattr +a), so it cannot be replaced"
    return None


def probe_outputs(directory: Path, targets: str) -> None:
    """Raise OSError naming the first entry of ``directory`` whose name is an output name
    (matching ``targets``) but which no output could replace: a directory, or an immutable or
    append-only file."""
    target = re.compile(targets)
    for entry in sorted(Path(directory).iterdir()):
        if not target.fullmatch(entry.name):
            continue
        if entry.is_dir() and not entry.is_symlink():
            raise OSError(errno.EISDIR, "is a directory where an output file goes; move it away",
                          str(entry))
        locked = locked_reason(entry)
        if locked:
            raise OSError(errno.EPERM, locked, str(entry))


def probe_writable(directory: Path) -> None:
    """Create ``directory`` (and parents) and check that a file can be written in it.

    The probe is an unnamed file (``tempfile.TemporaryFile``): nothing is left behind, and the
    error names the directory, never a temporary file.

    Raises
    ------
    OSError
        With ``filename`` set to ``directory`` and ``strerror`` saying why.
    """
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        if isinstance(exc, FileExistsError) or (directory.exists() and not directory.is_dir()):
            reason = "exists and is not a directory"
        raise OSError(exc.errno, reason, str(directory)) from None


def read_limited(path: Path, limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, never blocking or unbounded.

    A link is followed and what it points to is checked: a FIFO (which would block), a device
    (``/dev/zero`` never ends), a directory, or a file larger than ``limit`` is refused unread.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    OSError
        With ``strerror`` saying why (not a regular file, too large, unreadable) and
        ``filename`` set to ``path``.
    """
    st = os.stat(path)
    _check_regular(st, path, limit)
    # O_NONBLOCK: a FIFO put there since the stat opens at once (and is then refused).
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        _check_regular(os.fstat(fd), path, limit)
        with os.fdopen(os.dup(fd), "rb") as f:
            data = f.read(limit + 1)
    finally:
        os.close(fd)
    if len(data) > limit:   # grew since the stat
        raise OSError(errno.EFBIG, f"is larger than {limit} bytes", str(path))
    return data


def _check_regular(st: os.stat_result, path: Path, limit: int) -> None:
    if not stat.S_ISREG(st.st_mode):
        raise OSError(errno.EINVAL, "is not a regular file", str(path))
    if st.st_size > limit:
        raise OSError(errno.EFBIG, f"is larger than {limit} bytes", str(path))
