"""Files written only where they are named: never through a symbolic link, never half.

:func:`replacing` writes a file whole or not at all: a new temporary file beside it, created with
``O_CREAT | O_EXCL | O_NOFOLLOW`` (so never an existing file, nor a link planted at its name),
flushed to disk and renamed over the name. A rename replaces a link at the name by the file; the
link's target is never opened. :func:`create_new` opens a file that must not exist yet the same
way. :func:`within` tells whether a path, links resolved, lies inside a folder.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path
from typing import IO, Iterator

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
