"""Reading a dataset: :func:`open` gives the manifest, the signals as NumPy arrays, the indicators
as a table, and shard-by-shard iteration with bounded memory (for PyTorch, see the README).

Only complete datasets open (the manifest is written last). Tables are pyarrow; ``to_pandas()`` of
any of them gives pandas (installed separately). A manifest naming a shard outside the dataset
(an absolute path, ``..``, or a link leading out) is refused, naming the row.
"""

from __future__ import annotations

import json
from pathlib import Path, PurePosixPath
from typing import Any, Iterator, Sequence

import numpy as np

from ..io.files import within
from .layout import MANIFEST_NAME, DatasetError
from .shard import FORMAT, META_KEY, SIGNAL_COLUMNS, record_rpm


def open(path: str | Path) -> "Dataset":
    """Open the dataset in directory ``path``.

    Raises:
        DatasetError: when ``path`` holds no complete dataset (no manifest) or one of another
            format.
    """
    return Dataset(Path(path))


class Dataset:
    """A dataset on disk.

    Attributes:
        path: its directory.
        manifest: the manifest (pyarrow Table, one row per record, ordered by record_id).
        info: the manifest's metadata (spec, dtype, bearing, counts).
    """

    def __init__(self, path: Path) -> None:
        import pyarrow.parquet as pq

        self.path = path
        file = path / MANIFEST_NAME
        if not file.is_file():
            raise DatasetError(f"{path}: no {MANIFEST_NAME}: not a complete dataset (a run that "
                               "stopped early finishes with --resume)")
        try:
            self.manifest = pq.read_table(file)
        except (OSError, ValueError) as exc:
            raise DatasetError(f"{file}: unreadable ({exc})") from None
        meta = self.manifest.schema.metadata or {}
        if META_KEY not in meta:
            raise DatasetError(f"{file}: not a bearing_ros dataset manifest")
        self.info: dict[str, Any] = json.loads(meta[META_KEY])
        if self.info.get("format") != FORMAT:
            raise DatasetError(f"{file}: dataset format {self.info.get('format')}, this reader "
                               f"reads {FORMAT}")
        self._shard = self.manifest.column("shard").to_numpy(zero_copy_only=False).astype(str)
        self._row = self.manifest.column("row").to_numpy()
        for name in self.shards():
            if self._outside(name):
                row = int(np.flatnonzero(self._shard == name)[0])
                raise DatasetError(f"{file}: row {row} names shard {name!r}, outside the "
                                   "dataset (absolute, '..' or a link leading out): not read")

    def __len__(self) -> int:
        return self.manifest.num_rows

    @property
    def conditions(self) -> tuple[str, ...]:
        """The label names, in the spec's order (``labels()`` indexes these)."""
        return tuple(self.info["spec"]["conditions"]) if not self.info["spec"]["grid"] else \
            tuple(self.info["spec"]["grid"]["condition"])

    def labels(self) -> np.ndarray:
        """Each record's condition as an index into :attr:`conditions` (int64)."""
        names = self.manifest.column("condition").to_numpy(zero_copy_only=False).astype(str)
        lookup = {c: k for k, c in enumerate(self.conditions)}
        return np.array([lookup[c] for c in names], dtype=np.int64)

    def shards(self) -> list[str]:
        """Shard paths relative to the directory, in order of first appearance."""
        return list(dict.fromkeys(self._shard.tolist()))

    def _outside(self, name: str) -> bool:
        """Whether shard path ``name`` leads out of the dataset's directory."""
        relative = PurePosixPath(name)
        return relative.is_absolute() or ".." in relative.parts or Path(name).is_absolute() \
            or not within(self.path / name, self.path)

    def read_shard(self, name: str, columns: Sequence[str] | None = None) -> Any:
        """One shard as a pyarrow Table (all columns, or ``columns``).

        Raises:
            DatasetError: for a path that leads out of the dataset.
        """
        import pyarrow.parquet as pq

        if self._outside(name):
            raise DatasetError(f"{name!r}: outside the dataset {self.path}: not read")
        return pq.read_table(self.path / name, columns=list(columns) if columns else None)

    def iter_shards(self, columns: Sequence[str] | None = None) -> Iterator[Any]:
        """Every shard in turn as a pyarrow Table: memory for one shard at a time."""
        for name in self.shards():
            yield self.read_shard(name, columns)

    def shard_signals(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Record ids and signals of one shard, (rows,) and (rows, 2, samples), stored dtype."""
        table = self.read_shard(name, ("record_id",) + SIGNAL_COLUMNS)
        signals = np.stack([stack_lists(table.column(c)) for c in SIGNAL_COLUMNS], axis=1)
        return table.column("record_id").to_numpy(), signals

    def signals(self, record_ids: Sequence[int] | np.ndarray | None = None) -> np.ndarray:
        """Signals of the records (all by default, in the order given), (n, 2, samples) in the
        stored dtype, axes ``x``, ``y`` (m/s^2). Reads only the shards that hold them."""
        ids = np.arange(len(self)) if record_ids is None else np.asarray(record_ids, np.int64)
        if ids.size and (ids.min() < 0 or ids.max() >= len(self)):
            raise DatasetError(f"record ids must lie in 0..{len(self) - 1}")
        out: np.ndarray | None = None
        wanted = self._shard[ids]
        for name in dict.fromkeys(wanted.tolist()):
            where = np.flatnonzero(wanted == name)
            _, signals = self.shard_signals(name)
            if out is None:
                out = np.empty((ids.size,) + signals.shape[1:], signals.dtype)
            out[where] = signals[self._row[ids[where]]]
        return out if out is not None else np.empty((0, len(SIGNAL_COLUMNS), 0), np.float32)

    def speed_rpm(self, record_id: int) -> np.ndarray:
        """The shaft speed at every sample of a record, rev/min
        (:func:`~bearing_ros.dataset.shard.record_rpm`: constant but on a run-up or coast-down;
        a manifest without ``rpm_end_ratio`` holds steady records)."""
        if not 0 <= record_id < len(self):
            raise DatasetError(f"record ids must lie in 0..{len(self) - 1}")
        row = {c: self.manifest.column(c)[record_id].as_py()
               for c in ("rpm", "duration_s", "fs_hz")}
        return record_rpm(row["rpm"], float(self.rpm_end_ratios()[record_id]),
                          row["duration_s"], row["fs_hz"])

    def rpm_end_ratios(self) -> np.ndarray:
        """Every record's ``rpm_end_ratio`` (float64; all 1, steady, for a manifest made before
        the column existed)."""
        if "rpm_end_ratio" not in self.manifest.column_names:
            return np.ones(len(self))
        return self.manifest.column("rpm_end_ratio").to_numpy().astype(np.float64)

    def indicators(self) -> Any:
        """The manifest joined with every shard's indicator columns (no signals), ordered by
        record_id: a pyarrow Table for a baseline classifier (``.to_pandas()`` for pandas)."""
        return self._joined(signals=False)

    def table(self) -> Any:
        """The manifest joined with everything of the shards, signals included (memory for the
        whole dataset), as a pyarrow Table ordered by record_id."""
        return self._joined(signals=True)

    def _joined(self, signals: bool) -> Any:
        import pyarrow as pa

        parts = [table if signals else table.drop_columns(
                     [c for c in SIGNAL_COLUMNS if c in table.column_names])
                 for table in self.iter_shards()]
        shards = pa.concat_tables(parts)
        order = np.argsort(shards.column("record_id").to_numpy(), kind="stable")
        shards = shards.take(pa.array(order)).drop_columns(["record_id"])
        joined = self.manifest
        for name in shards.column_names:
            joined = joined.append_column(name, shards.column(name))
        return joined


def stack_lists(column: Any) -> np.ndarray:
    """A column of equal-length lists as a 2-D NumPy array (rows, length), without a copy per
    row."""
    import pyarrow as pa

    array = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    lengths = array.value_lengths().to_numpy() if len(array) else np.zeros(0, np.int64)
    if lengths.size and np.any(lengths != lengths[0]):
        raise DatasetError("signals of unequal length")
    width = int(lengths[0]) if lengths.size else 0
    return array.flatten().to_numpy().reshape(len(array), width)

