"""The file an MCAP writer writes: created here (never a link's target), unbuffered whole writes,
cut back on an error, room reserved past its end (Linux ``fallocate(FALLOC_FL_KEEP_SIZE)``, the
process's ``RLIMIT_FSIZE`` respected); an overwriting writer replaces only an MCAP file.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import os
import resource
from pathlib import Path

from ..files import create_new
from .definitions import OutputExists

MAGIC = b"\x89MCAP0\r\n"
"""How an MCAP file starts (and ends)."""

_LIBC = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
_FALLOCATE = getattr(_LIBC, "fallocate", None)
if _FALLOCATE is not None:
    _FALLOCATE.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64]
FALLOC_FL_KEEP_SIZE = 1


def _remove_old_log(path: Path) -> None:
    """Remove the MCAP file ``path`` that an overwriting writer replaces.

    Raises:
        OutputExists: for a link, a folder, or a file that is not an MCAP file (kept).
    """
    if path.is_symlink() or not path.is_file():
        raise OutputExists(f"{path} is {'a link' if path.is_symlink() else 'not a file'}; not "
                           "overwritten")
    try:
        with path.open("rb") as f:
            magic = f.read(len(MAGIC))
    except OSError as exc:
        raise OutputExists(f"{path}: cannot read ({exc.strerror}); not overwritten") from None
    if magic != MAGIC:
        raise OutputExists(f"{path} is not an MCAP file; not overwritten")
    path.unlink()


class FileSink:
    """The output file: unbuffered whole writes, cutting back, reserving room past its end."""

    def __init__(self, path: Path, overwrite: bool) -> None:
        if overwrite and (path.exists() or path.is_symlink()):
            _remove_old_log(path)
        try:
            self.fd = create_new(path, mode=0o644)
        except FileExistsError:
            raise OutputExists(f"{path} exists; not overwritten") from None
        self.offset = 0
        self.broken = False  # a failed write could not be cut back: append nothing more
        self.can_reserve = _FALLOCATE is not None
        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        self.size_limit = None if limit == resource.RLIM_INFINITY else int(limit)

    def write(self, data: bytes) -> None:
        """Write all of ``data``; on an error cut the file back to where it was, then raise."""
        if self.broken:
            raise OSError(errno.EIO, "an earlier write could not be undone")
        start, view = self.offset, memoryview(data)
        try:
            while view:
                n = os.write(self.fd, view)
                self.offset += n
                view = view[n:]
        except OSError:
            try:
                self.cut(start)
            except OSError:
                self.broken = True
            raise

    def cut(self, offset: int) -> None:
        """Truncate the file to ``offset`` and continue writing there."""
        os.ftruncate(self.fd, offset)
        os.lseek(self.fd, offset, os.SEEK_SET)
        self.offset = offset

    def room(self, nbytes: int) -> bool:
        """Whether ``nbytes`` more fit: within the file-size limit, and reserved on disk
        (where the file system supports it)."""
        if self.size_limit is not None and self.offset + nbytes > self.size_limit:
            return False
        if not self.can_reserve:
            return True
        if _FALLOCATE(self.fd, FALLOC_FL_KEEP_SIZE, self.offset, nbytes) == 0:
            return True
        code = ctypes.get_errno()
        if code in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
            return False
        self.can_reserve = False  # EOPNOTSUPP and the like: write without reserving
        return True

    def close(self) -> None:
        """Release the reserved room past the end and close."""
        try:
            os.ftruncate(self.fd, self.offset)
        finally:
            os.close(self.fd)
