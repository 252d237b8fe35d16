"""Bag folders as ``ros2 bag record -s mcap`` writes them: ``NAME/metadata.yaml`` and
``NAME/NAME_0.mcap``, ``NAME_1.mcap`` ... (split by size or duration), and where a log's files
are.

:class:`BagWriter` writes ``metadata.yaml`` when it opens the folder, at every split and at
close, so a folder left by a killed recorder lists every file but the one being written (and
counts as of the last split); ``bearing-ros log recover`` rebuilds it. :func:`open_writer` picks
a bag folder or, for a name ending in ``.mcap``, a single file.
"""

from __future__ import annotations

import contextlib
import re
import time
from pathlib import Path
from typing import Any, Sequence

from .definitions import LogError, OutputExists
from .metadata import (METADATA_FILE, STORAGE_IDENTIFIER, FileSpan, TopicCount, bag_metadata,
                       read_metadata_yaml, write_metadata_yaml)
from .qos import QosProfile
from .writer import ChunkPolicy, McapLogWriter, WriteFailure

SUFFIX = ".mcap"
_SPLIT = re.compile(r"_(\d+)\.mcap$")


def default_bag_name() -> str:
    """rosbag2's default bag name for now: ``rosbag2_YYYY_MM_DD-HH_MM_SS`` (local time)."""
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def log_files(path: str | Path) -> list[Path]:
    """The MCAP files of a log in recording order: the file itself, or a bag folder's files
    (``metadata.yaml``'s ``relative_file_paths``, then any other ``*.mcap`` by split index).

    Raises:
        LogError: when ``path`` is neither an MCAP file nor a folder holding one.
    """
    path = Path(path)
    if not path.is_dir():
        if not path.exists():
            raise LogError(f"{path}: no such file or folder")
        return [path]
    listed = []
    info = read_metadata_yaml(path)
    for name in (info or {}).get("relative_file_paths", []):
        file = path / Path(str(name)).name
        if file.is_file() and file not in listed:
            listed.append(file)

    def order(p: Path) -> tuple[int, str]:
        match = _SPLIT.search(p.name)
        return (int(match.group(1)) if match else -1, p.name)

    listed += sorted((p for p in path.glob("*" + SUFFIX) if p not in listed), key=order)
    if not listed:
        raise LogError(f"{path}: a folder without MCAP files, not a bag")
    return listed


def bag_files_to_replace(folder: Path) -> list[Path]:
    """What overwriting the bag folder ``folder`` removes: its ``metadata.yaml``, the files it
    names, and the next split file a killed recorder may have opened before listing it.

    Raises:
        OutputExists: naming the reason, when ``folder``'s ``metadata.yaml`` is
            missing, not rosbag2 metadata of an MCAP bag, or names anything but plain ``.mcap``
            file names, or the folder holds anything else (nothing is removed then).
    """
    def refuse(reason: str) -> OutputExists:
        return OutputExists(f"{folder}: {reason}; not overwritten")

    entries = {p.name: p for p in folder.iterdir()}
    if not entries:
        return []
    if METADATA_FILE not in entries or not entries[METADATA_FILE].is_file() \
            or entries[METADATA_FILE].is_symlink():
        raise refuse(f"no {METADATA_FILE} file naming its files: not a bag folder")
    try:
        info = read_metadata_yaml(folder)
    except LogError as exc:
        raise refuse(str(exc).removeprefix(f"{folder / METADATA_FILE}: ")) from None
    names = info["relative_file_paths"]
    if info.get("storage_identifier") != STORAGE_IDENTIFIER \
            or not isinstance(info.get("version"), int) or not all(
            isinstance(n, str) and n == Path(n).name and n.endswith(SUFFIX) for n in names):
        raise refuse(f"{METADATA_FILE} is not an MCAP bag's (storage "
                     f"{info.get('storage_identifier')!r}, files {names[:3]!r})")
    ours = {METADATA_FILE, *names, f"{folder.name}_{len(names)}{SUFFIX}"}
    others = sorted(name for name in entries if name not in ours
                    and not (name.startswith(f".{METADATA_FILE}.") and name.endswith(".tmp")))
    if others:
        raise refuse(f"holds files its {METADATA_FILE} does not name ({', '.join(others[:3])}"
                     f"{' ...' if len(others) > 3 else ''})")
    folders = [name for name, p in entries.items() if p.is_dir() and not p.is_symlink()]
    if folders:
        raise refuse(f"{folders[0]} is a folder, not a bag file")
    return [folder / name for name in entries if name != METADATA_FILE] \
        + [folder / METADATA_FILE]


class BagWriter:
    """Write a rosbag2 bag folder of MCAP files (see the module docstring).

    Same use as :class:`~.writer.McapLogWriter`: :meth:`add_topic`, :meth:`write`,
    :meth:`flush_due`, :meth:`close`.

    Args:
        folder: the bag folder; its name names the files (``<name>_<k>.mcap``).
        policy: chunk size, age and compression of every file.
        max_file_bytes: start a new file once one reaches this size (0: never), bytes.
        max_file_s: start a new file before one spans this much log time (0: never), s.
        overwrite: replace an existing bag in ``folder``: only the files its ``metadata.yaml``
            names (:func:`bag_files_to_replace`; anything else there refuses it).
    """

    def __init__(self, folder: str | Path, policy: ChunkPolicy = ChunkPolicy(), *,
                 max_file_bytes: int = 0, max_file_s: float = 0.0,
                 overwrite: bool = False) -> None:
        self.path = Path(folder)
        if max_file_bytes < 0 or max_file_s < 0:
            raise LogError("split limits must not be negative")
        self.policy = policy
        self.max_file_bytes, self.max_file_s = int(max_file_bytes), float(max_file_s)
        if self.path.exists() or self.path.is_symlink():
            if not overwrite:
                raise OutputExists(f"{self.path} exists; not overwritten")
            if not self.path.is_dir() or self.path.is_symlink():
                raise OutputExists(f"{self.path} exists and is not a folder; not overwritten")
            for p in bag_files_to_replace(self.path):
                p.unlink()
        self.path.mkdir(parents=True, exist_ok=True)
        self._topics: dict[str, TopicCount] = {}
        self._definitions: dict[str, str] = {}
        self._closed: list[FileSpan] = []
        self.lost = 0
        self.failure: WriteFailure | None = None
        self._file = self._open_file()
        self._file_first_ns: int | None = None
        try:
            self._write_yaml()
        except WriteFailure:
            with contextlib.suppress(LogError):
                self._file.close()
            raise

    @property
    def files(self) -> list[Path]:
        """The bag's files so far."""
        return [self.path / s.name for s in self._closed] + [self._file.path]

    @property
    def topics(self) -> dict[str, int]:
        """Messages on disk per topic, over all files."""
        current = self._file.topics
        return {name: sum(s.topics.get(name, 0) for s in self._closed) + current.get(name, 0)
                for name in self._topics}

    @property
    def pending(self) -> int:
        """Messages in the chunk being filled."""
        return self._file.pending

    @property
    def closed(self) -> bool:
        return self._file.closed

    def metadata(self) -> dict[str, Any]:
        """rosbag2's bag metadata of what is on disk so far (every file)."""
        counts = self.topics
        topics = [TopicCount(t.name, t.type_name, t.offered_qos, t.type_hash, counts[t.name])
                  for t in self._topics.values()]
        return bag_metadata(topics, [*self._closed, self._file.span])

    def add_topic(self, topic: str, type_name: str,
                  offered_qos: Sequence[QosProfile] = (), type_hash: str | None = None,
                  definition: str | None = None) -> None:
        """Register a topic in the current file and every later one (arguments of
        :meth:`McapLogWriter.add_topic`)."""
        self._guard(self._file.add_topic, topic, type_name, offered_qos, type_hash, definition)
        added = self._file.topic_counts[-1]
        self._topics[topic] = TopicCount(topic, type_name, added.offered_qos, added.type_hash)
        self._definitions[type_name] = self._file.schema_text(type_name)

    def write(self, topic: str, data: bytes, log_time_ns: int | None = None,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one message (see :meth:`McapLogWriter.write`), starting a new file first when
        the current one has reached its size or would span more than its duration."""
        if self.failure is not None:
            self.lost += 1
            self.failure.lost = self.lost
            raise self.failure
        log_ns = time.time_ns() if log_time_ns is None else int(log_time_ns)
        if self.max_file_s and self._file_first_ns is not None \
                and log_ns - self._file_first_ns >= self.max_file_s * 1e9:
            self._split()
        if self._file_first_ns is None:
            self._file_first_ns = log_ns
        self._guard(self._file.write, topic, data, log_ns, publish_time_ns, sequence)
        if self.max_file_bytes and self._file.size >= self.max_file_bytes:
            self._split()

    def flush_due(self, now_ns: int | None = None) -> bool:
        """Close the current chunk if it is old enough (:meth:`McapLogWriter.flush_due`)."""
        if self.failure is not None or self._file.closed:
            return False
        written = self._guard(self._file.flush_due, now_ns)
        if self.max_file_bytes and self._file.size >= self.max_file_bytes:
            self._split()
        return written

    def close(self) -> None:
        """Close the current file and write the final ``metadata.yaml`` (idempotent)."""
        if self._file.closed:
            return
        self._guard(self._file.close)
        self._write_yaml()

    def _open_file(self) -> McapLogWriter:
        name = f"{self.path.name}_{len(self._closed)}{SUFFIX}"
        writer = McapLogWriter(self.path / name, self.policy, metadata=self.metadata)
        for t in self._topics.values():
            writer.add_topic(t.name, t.type_name, t.offered_qos, t.type_hash,
                             self._definitions[t.type_name])
        return writer

    def split(self) -> None:
        """Close the current file and go on in the next one."""
        if self.failure is None and not self._file.closed:
            self._split()

    def _split(self) -> None:
        self._guard(self._file.close)
        self._closed.append(self._file.span)
        try:
            new = self._open_file()
        except WriteFailure as failure:  # the bag ends with the file just closed
            (self.path / f"{self.path.name}_{len(self._closed)}{SUFFIX}").unlink(missing_ok=True)
            self._closed.pop()
            failure.lost = 0
            self._guard(self._raise, failure)
        self._file, self._file_first_ns = new, None
        self._write_yaml()

    @staticmethod
    def _raise(failure: WriteFailure) -> None:
        raise failure

    def _write_yaml(self) -> None:
        """Bring ``metadata.yaml`` up to date; a failure to do so stops the bag (the MCAP files
        are complete, the folder's metadata is not)."""
        try:
            write_metadata_yaml(self.path, self.metadata())
        except OSError as exc:
            self.failure = WriteFailure(self.path / METADATA_FILE,
                                        f"{METADATA_FILE} not written ({exc.strerror or exc})",
                                        sum(self.topics.values()), self.lost,
                                        self._file.closed)
            raise self.failure from exc

    def _guard(self, call: Any, *args: Any) -> Any:
        """Run a file operation; on a :class:`WriteFailure` give it the bag's counts, bring
        ``metadata.yaml`` up to date (when the disk still takes it) and raise it."""
        try:
            return call(*args)
        except WriteFailure as failure:
            self.lost += failure.lost
            failure.written, failure.lost = sum(self.topics.values()), self.lost
            self.failure = failure
            try:
                write_metadata_yaml(self.path, self.metadata())
            except OSError as exc:
                failure.reason += f"; {METADATA_FILE} not updated ({exc.strerror or exc})"
            raise


def open_writer(output: str | Path, policy: ChunkPolicy = ChunkPolicy(), *,
                max_file_bytes: int = 0, max_file_s: float = 0.0,
                overwrite: bool = False) -> BagWriter | McapLogWriter:
    """A bag folder writer for ``output``, or a single-file writer when it ends in ``.mcap``
    (which cannot split).

    Raises:
        OutputExists: when ``output`` exists and not ``overwrite``.
        LogError: for split limits on a single file.
    """
    output = Path(output)
    if output.suffix == SUFFIX:
        if max_file_bytes or max_file_s:
            raise LogError(f"{output}: a single .mcap file cannot be split; give a bag folder "
                           "name (without .mcap) to split")
        return McapLogWriter(output, policy, overwrite=overwrite)
    return BagWriter(output, policy, max_file_bytes=max_file_bytes, max_file_s=max_file_s,
                     overwrite=overwrite)
