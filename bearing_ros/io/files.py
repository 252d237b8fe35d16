"""Files written only where they are named (never through a symbolic link, never half), and
read only when they are regular files.

:func:`replacing` writes a file whole or not at all: a new temporary file beside it, created with
``O_CREAT | O_EXCL | O_NOFOLLOW`` (so never an existing file, nor a link planted at its name),
flushed to disk and renamed over the name. A rename replaces a link at the name by the file; the
link's target is never opened. :func:`create_new` opens a file that must not exist yet the same
way. :func:`within` tells whether a path, links resolved, lies inside a folder.

:func:`open_regular` opens a file to read only when it is a regular file (a FIFO, a device, a
directory or a socket refused, before a read could block on it); :func:`read_regular` reads one
whole, up to a size, in a thread of its own and within :data:`READ_WAIT_S`, so that a caller (a
node's parameter callback) answers at once, whatever the file system does.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
import threading
from pathlib import Path
from typing import IO, Iterator

from ..limits import shown_path

NEW_FILE_FLAGS = os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
"""How a new file is opened: created here, never an existing file or a link's target."""


def create_new(path: Path, flags: int = os.O_WRONLY, mode: int = 0o666) -> int:
    """A descriptor of ``path``, a file created now (``mode`` less the umask).

    Raises:
        FileExistsError: when anything, a dangling link included, has that name.
    """
    return os.open(path, flags | NEW_FILE_FLAGS, mode)


def temporary_name(path: Path) -> Path:
    """``.NAME.<random>.tmp`` beside ``path``: where :func:`replacing` writes first."""
    return path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")


@contextlib.contextmanager
def replacing(path: str | Path, mode: str = "w+b", encoding: str | None = None
              ) -> Iterator[IO]:
    """A handle to write ``path``'s new content to; on a clean exit the content is flushed to
    disk and renamed over ``path`` (a link there is replaced, its target untouched), on an
    exception the temporary file is removed and ``path`` is as it was.

    Args:
        mode: ``"w+b"`` (bytes, readable back before the rename) or ``"w"`` (text).
        encoding: of text.
    """
    path = Path(path)
    tmp = temporary_name(path)
    fd = create_new(tmp, os.O_RDWR)
    try:
        with os.fdopen(fd, mode, encoding=encoding) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_replacing(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` through :func:`replacing`."""
    with replacing(path, "w+b") as handle:
        handle.write(data.encode("utf-8") if isinstance(data, str) else data)


def within(path: str | Path, root: str | Path) -> bool:
    """Whether ``path``, every link resolved, lies inside ``root`` (itself resolved)."""
    return Path(path).resolve().is_relative_to(Path(root).resolve())


READ_WAIT_S = 2.0
"""Longest wait for :func:`read_regular`, s (a local file of a few kB takes well under 1 ms)."""
_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _not_regular(path: str | Path, mode: int) -> ValueError | None:
    if stat.S_ISREG(mode):
        return None
    kind = next((name for test, name in _KINDS if test(mode)), "not a file")
    return ValueError(f"{shown_path(path)}: {kind}, not a regular file")


def open_regular(path: str | Path) -> int:
    """A descriptor of ``path`` (links followed) opened to read, when it is a regular file.

    Nothing else is opened: the kind is looked at before the open and again on the open
    descriptor (opened non-blocking, so that a FIFO put there in between does not block).

    Raises:
        ValueError: naming the file and its kind, for a directory, FIFO, device or socket.
        OSError: when it cannot be opened.
    """
    refusal = _not_regular(path, os.stat(path).st_mode)
    if refusal is not None:
        raise refusal
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        refusal = _not_regular(path, os.fstat(fd).st_mode)
        if refusal is not None:
            raise refusal
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def read_regular(path: str | Path, max_bytes: int, wait_s: float = READ_WAIT_S) -> bytes:
    """The content of the regular file ``path``, of at most ``max_bytes``, read in a thread of
    its own (:func:`open_regular`) and waited for at most ``wait_s``.

    Raises:
        ValueError: naming the file: not a regular file, larger than ``max_bytes``, or not read
            within ``wait_s`` (a file system that hangs; the thread is left to it).
        OSError: when it cannot be opened or read.
    """
    outcome: list[bytes | BaseException] = []
    done = threading.Event()

    def read() -> None:
        try:
            with os.fdopen(open_regular(path), "rb") as handle:
                outcome.append(handle.read(max_bytes + 1))
        except BaseException as exc:  # handed to the caller's thread
            outcome.append(exc)
        finally:
            done.set()

    threading.Thread(target=read, name="file reader", daemon=True).start()
    name = shown_path(path)
    if not done.wait(wait_s):
        raise ValueError(f"{name}: not read within {wait_s:g} s (a file system that hangs?)")
    result = outcome[0]
    if isinstance(result, BaseException):
        raise result
    if len(result) > max_bytes:
        raise ValueError(f"{name}: larger than {max_bytes} bytes")
    return result
